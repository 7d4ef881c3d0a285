"""Job planning (toon_core.batch.jobs) and frame patterns (toon_core.io.frames): known answers."""

from __future__ import annotations

import time

import pytest

from toon_core.batch.jobs import FrameJob, FrameResult, Tally, frame_jobs, plan_jobs, skip_existing
from toon_core.errors import ParameterError
from toon_core.io.frames import frame_path, has_frame_placeholder, parse_frames


@pytest.mark.parametrize("text, frames", [
    ("1-5", [1, 2, 3, 4, 5]),
    ("1-10x3", [1, 4, 7, 10]),
    ("1,5,9", [1, 5, 9]),
    (" 7 ", [7]),
    ("1-3, 2-4", [1, 2, 3, 4]),  # duplicates dropped, order kept
    ("5-3", [5, 4, 3]),  # backwards
    ("-2-1", [-2, -1, 0, 1]),
])
def test_frame_ranges(text, frames):
    assert parse_frames(text) == frames


@pytest.mark.parametrize("text", ["", "1,,2", "abc", "1-", "1-5x0", "1.5"])
def test_bad_frame_ranges_are_parameter_errors(text):
    with pytest.raises(ParameterError, match="frames: "):
        parse_frames(text)


def test_a_huge_range_fails_at_once():
    started = time.perf_counter()
    with pytest.raises(ParameterError, match="more than 100000 frames"):
        parse_frames("1-100000000")
    with pytest.raises(ParameterError, match="more than 100000 frames"):
        parse_frames("1-60000,100001-160000")
    assert time.perf_counter() - started < 1.0
    assert len(parse_frames("1-100000")) == 100000


def test_the_last_run_of_hashes_in_the_file_name_is_the_frame():
    assert frame_path("a_#_b_###.exr", 7) == "a_#_b_007.exr"
    assert frame_path("out#2/x_####.png", 12) == "out#2/x_0012.png"
    assert frame_path("out#2/x.png", 12) == "out#2/x0012.png"
    assert frame_path("shot_####.exr", -3) == "shot_-0003.exr"  # as Blender's frame_path(frame=-3) writes it
    assert has_frame_placeholder("a/b_##.png") and not has_frame_placeholder("out#2/x.png")


def test_plans_name_outputs_and_create_folders(tmp_path):
    jobs = plan_jobs([str(tmp_path / "in" / "shot_####.exr")], str(tmp_path / "out" / "sub") + "/", ["toon", "pen"], "3,4")
    assert [job.frame for job in jobs] == [3, 4]
    assert jobs[0].source == tmp_path / "in" / "shot_0003.exr"
    assert jobs[0].outputs == {"toon": tmp_path / "out" / "sub" / "shot_0003_toon.png",
                               "pen": tmp_path / "out" / "sub" / "shot_0003_pen.png"}
    assert (tmp_path / "out" / "sub").is_dir()
    assert jobs[1].label() == f"{tmp_path / 'out' / 'sub' / 'shot_0004_'}{{toon,pen}}.png"


@pytest.mark.parametrize("inputs, output, styles, message", [
    (["a_0001.exr", "b_0001.exr"], "x_####.png", ["toon"], "a_0001.exr and b_0001.exr would both write x_0001.png"),
    (["a_0001.exr", "b_0002.exr"], "x.png", ["toon"], "several frames would write the same file"),
    (["a_0001.exr"], "x.png", ["toon", "pen"], "several styles (toon, pen) would write the same file"),
    (["a_0001.exr"], "x.jpg", ["toon"], "use a .png or .exr file name"),
    (["a_0001.exr"], "a_0001.exr", ["toon"], "is one of the inputs"),
    (["shot.exr"], "x_####.png", ["toon"], "no frame number in the file name"),
])
def test_plans_refuse_what_cannot_be_written(tmp_path, monkeypatch, inputs, output, styles, message):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ParameterError) as error:
        plan_jobs(inputs, output, styles)
    assert message in str(error.value)
    assert list(tmp_path.iterdir()) == []


def test_frame_jobs_for_rendered_frames_and_skip_existing(tmp_path):
    jobs = frame_jobs([1, 2, 3], tmp_path / "o" / "f_####_{style}.png", ["toon", "pen"], tmp_path / "p_####.exr")
    assert jobs[1] == FrameJob(2, tmp_path / "p_0002.exr",
                               {"toon": tmp_path / "o" / "f_0002_toon.png", "pen": tmp_path / "o" / "f_0002_pen.png"})
    for path in (*jobs[0].outputs.values(), jobs[2].outputs["toon"]):
        path.write_bytes(b"x")
    todo, done = skip_existing(jobs)
    assert [j.frame for j in todo] == [2, 3] and [j.frame for j in done] == [1]
    with pytest.raises(ParameterError, match="several frames would write the same file"):
        frame_jobs([1, 2], tmp_path / "one.png", ["toon"], tmp_path / "p_####.exr")


def test_the_tally_counts_and_says_what_failed(tmp_path):
    a, b, c = (FrameJob(f, tmp_path / f"s_{f}.exr", {"toon": tmp_path / f"o_{f}.png"}) for f in (1, 2, 3))
    tally = Tally(total=3)
    tally.add(FrameResult(c, error="damaged\nsecond line"))
    tally.add(FrameResult(a))
    tally.add(FrameResult(b, skipped=True))
    assert tally.exit_code() == 1
    assert tally.summary() == [
        "wrote 1 image(s) from 1 of 3 input(s), 1 skipped (outputs exist), 1 failed",
        "1 input(s) failed:",
        f"  {tmp_path / 's_3.exr'}: damaged\n    second line",
    ]
    tally.interrupted = True
    assert tally.exit_code() == 130
