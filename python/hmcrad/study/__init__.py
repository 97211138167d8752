"""The speed-against-accuracy study: jobs (what to run), analysis (reading run files), tables and plots.
Entry point: `scripts/study` or `python3 -m hmcrad.study --source SOURCE_TREE`."""
from .jobs import Job, build_jobs
from .cli import main

__all__ = ["Job", "build_jobs", "main"]
