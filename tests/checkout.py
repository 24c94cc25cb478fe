"""Where the checkout under test is: tests in subfolders of tests/ find the examples and docs
from here, whatever their own depth."""

from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
