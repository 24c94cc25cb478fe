"""MkDocs hook (mkdocs.yml `hooks:`): links from a docs page to a file of the repository outside
docs/ work on GitHub but not in the site. A link to a results file becomes a link to its generated
section (docs/results/); a link to any other repository file becomes its path in code, so
`mkdocs build --strict` stays strict about links that really are broken."""

from __future__ import annotations

import posixpath
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LINK = re.compile(r"\[([^\]]*)\]\((\.\./[^)#\s]+)(#[^)\s]*)?\)")


def repository_link(page_path: str, text: str, target: str) -> str | None:
    """The site's replacement for a link to `target` (relative to the page), or None to keep it."""
    page_dir = posixpath.dirname(page_path)
    in_repo = posixpath.normpath(posixpath.join("docs", page_dir, target))
    if in_repo.startswith("docs/") or in_repo.startswith("..") or not (ROOT / in_repo).exists():
        return None
    results = re.fullmatch(r"benchmarks/results/(\w+)\.json", in_repo)
    if results:
        suite = "suites" if '"tables"' in (ROOT / in_repo).read_text() else "benchmarks"
        to_results = posixpath.relpath(f"results/{suite}.md", page_dir or ".")
        return f"[{text}]({to_results}#{results.group(1)})"
    return f"{text} (`{in_repo}`)" if text.strip("`") != in_repo else f"`{in_repo}`"


def on_page_markdown(markdown: str, page, **_) -> str:
    def replace(match: re.Match) -> str:
        return repository_link(page.file.src_uri, match.group(1), match.group(2)) or match.group(0)

    return LINK.sub(replace, markdown)
