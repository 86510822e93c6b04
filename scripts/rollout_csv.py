"""Reads the CSVs `rollout` writes (one row per step, a header of column names) as columns of floats.
Shared by scripts/plot_gait.py, scripts/plot_task.py and scripts/plot_body.py."""
import csv
import sys


def read_columns(path, tool):
    """{column name: [float per row]}; exits naming `tool` and the file if it has no rows."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        sys.exit(f"{tool}: {path} has no rows")
    return {k: [float(r[k]) for r in rows] for k in rows[0]}


def read_runs(specs, tool, read=None):
    """[(label, columns)] from LABEL=CSV arguments; `read` (default read_columns) reads each file."""
    runs = []
    for spec in specs:
        label, sep, path = spec.partition("=")
        if not sep:
            sys.exit(f"{tool}: expected LABEL=CSV, got '{spec}'")
        runs.append((label, read(path) if read else read_columns(path, tool)))
    return runs
