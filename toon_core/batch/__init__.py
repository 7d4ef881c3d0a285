"""The command line and batch jobs: one frame pipeline for ``toon-core`` and batch renders.

- :mod:`.style_flags`: style flags built from the parameter dataclasses;
- :mod:`.jobs`: FrameJob, FrameResult, plan_jobs (naming, collision checks), skip_existing, Tally, exit codes;
- :mod:`.work`: StylizeWork, the per-frame read-stylize-write callable;
- :mod:`.runner`: run_jobs (serial, process pool, threads, or Dask);
- :mod:`.farm`: Dask distributed (connect, run_on_cluster);
- :mod:`.progress`: tqdm bar on a terminal, a line per frame otherwise;
- :mod:`.cli`: the ``toon-core`` command.
"""
