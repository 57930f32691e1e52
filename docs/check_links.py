"""Checks the built site offline: every internal link and anchor resolves, nothing is remote.

For every HTML page under the build folder: each ``href``/``src`` without a scheme must name an
existing file (and, with ``#fragment``, an element with that ``id`` on the target page); each
``src`` and each stylesheet ``href`` must be local (the site is viewed without network). Links to
other sites (``https://…`` anchors a reader may follow) are allowed but not fetched.

Run: ``python docs/check_links.py docs/_build/html``; exits 1 listing every problem.
"""

from __future__ import annotations

import sys
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit


class _Page(HTMLParser):
    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.ids: set[str] = set()
        self.links: list[tuple[str, str, str]] = []  # (tag, attribute, url)

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        for key in ("id", "name"):
            if a.get(key):
                self.ids.add(a[key])
        for key in ("href", "src"):
            if a.get(key) is not None:
                kind = a.get("rel", "") if tag == "link" else ""
                self.links.append((tag if not kind else f"link[{kind}]", key, a[key]))


def _parse(path: Path) -> _Page:
    page = _Page()
    page.feed(path.read_text("utf-8", errors="replace"))
    return page


def check(root: Path) -> list[str]:
    """Every problem found in the site under ``root`` (empty: all links resolve)."""
    root = root.resolve()
    pages = {p: _parse(p) for p in sorted(root.rglob("*.html"))}
    if not pages:
        return [f"no HTML pages under {root}"]
    problems = []
    for path, page in pages.items():
        rel = path.relative_to(root)
        for tag, attr, url in page.links:
            parts = urlsplit(url)
            if parts.scheme or url.startswith("//"):
                loads = attr == "src" or tag.startswith("link[")
                if loads and parts.scheme not in ("data",):
                    problems.append(f"{rel}: <{tag} {attr}> loads a remote resource {url}")
                continue
            if not parts.path and not parts.fragment:
                continue
            target = (path.parent / unquote(parts.path)).resolve() if parts.path else path
            if target.is_dir():
                target = target / "index.html"
            if not target.is_relative_to(root) or not target.exists():
                problems.append(f"{rel}: {url} → missing file {target}")
                continue
            if parts.fragment and target.suffix == ".html":
                ids = pages[target].ids if target in pages else _parse(target).ids
                if unquote(parts.fragment) not in ids:
                    problems.append(f"{rel}: {url} → no id {parts.fragment!r} in {target.name}")
    return problems


def main() -> int:
    root = Path(sys.argv[1] if len(sys.argv) > 1 else "docs/_build/html")
    problems = check(root)
    for p in problems:
        print(p)
    n = len(list(root.rglob("*.html")))
    print(f"{n} pages, {len(problems)} broken or remote links", file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
