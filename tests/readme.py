"""Code blocks of README.md, found by the HTML comment marker just above them."""

import re
from pathlib import Path

README = Path(__file__).resolve().parent.parent / "README.md"


def readme_block(marker: str) -> str:
    text = README.read_text()
    found = re.search(rf"<!-- {re.escape(marker)} -->\s*```\w*\n(.*?)```", text, re.S)
    if not found:
        raise AssertionError(f"README.md has no code block after <!-- {marker} -->")
    return found.group(1)
