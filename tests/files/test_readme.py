"""The README's Python example runs as written (documentation that cannot rot)."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[2] / "README.md"


def test_the_readme_python_example_runs():
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    assert blocks, "the README has no Python example"
    for block in blocks:
        exec(compile(block, str(README), "exec"), {})


def test_the_readme_names_both_make_commands():
    text = README.read_text()
    assert "make demo" in text and "make test" in text
