"""What the tests share: the repository's root, graph tools, scenario runs, bag checks."""
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]          # the repository
