"""The documentation is self-contained: no citation of files outside the repository, no dead links.

(a) No file under ``fusebench/`` or ``docs/``, nor ``README.md``, cites the former external
specification ("SPEC §N", ``SPEC.md``) or a path outside the repository (``../shared``).
(b) Every relative Markdown link in ``README.md`` and ``docs/*.md`` names an existing file, and
an ``#anchor`` names a heading of that file under GitHub's anchor rules.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MARKDOWN_FILES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
SCANNED_SUFFIXES = {".py", ".md", ".toml", ".txt", ".rst", ".cfg"}

# "SPEC" as a word (not MARKDOWN_SPECIAL), the spec's file name, and paths leaving the repository
EXTERNAL_CITATIONS = re.compile(
    r"\bSPEC\b|SPEC\.md|\.\./shared\b|(?<![\w/.])shared/data\b"
    r"|/work/"
)

FENCE = re.compile(r"^\s*(```|~~~)")
INLINE_CODE = re.compile(r"(`+)(?:(?!\1).)+?\1")
# [text](target) and ![alt](target), the target up to whitespace or ")"; an optional "title"
LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\]]*\])*\]\(\s*<?([^)\s>]*)>?(?:\s+\"[^\"]*\")?\s*\)")
HEADING = re.compile(r"^ {0,3}(#{1,6})\s+(.*?)\s*#*\s*$")
EXTERNAL_SCHEME = re.compile(r"^[a-zA-Z][a-zA-Z0-9+.-]*:")


def scanned_files() -> list[Path]:
    files = [ROOT / "README.md"]
    for folder in ("fusebench", "docs"):
        files += sorted(
            path
            for path in (ROOT / folder).rglob("*")
            if path.is_file()
            and path.suffix in SCANNED_SUFFIXES
            and "__pycache__" not in path.parts
        )
    return files


def prose_lines(text: str) -> list[tuple[int, str]]:
    """(line number, line) of the lines outside fenced code blocks."""
    lines, fenced = [], False
    for number, line in enumerate(text.splitlines(), start=1):
        if FENCE.match(line):
            fenced = not fenced
        elif not fenced:
            lines.append((number, line))
    return lines


def github_anchor(heading: str) -> str:
    """The anchor GitHub gives a heading: markup and punctuation dropped, lower case, spaces '-'."""
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # a link keeps its text
    text = re.sub(r"<[^>]+>", "", text).strip().lower()
    text = "".join(character for character in text if character.isalnum() or character in " -_")
    return text.replace(" ", "-")


def anchors(path: Path) -> set[str]:
    """Every heading anchor of a Markdown file; repeated headings get -1, -2, … as on GitHub."""
    found: set[str] = set()
    seen: dict[str, int] = {}
    for _, line in prose_lines(path.read_text(encoding="utf-8")):
        match = HEADING.match(line)
        if not match:
            continue
        anchor = github_anchor(match.group(2))
        count = seen.get(anchor, 0)
        seen[anchor] = count + 1
        found.add(anchor if count == 0 else f"{anchor}-{count}")
    return found


def relative_links(path: Path) -> list[tuple[int, str]]:
    """(line number, target) of every link that stays inside the repository."""
    links = []
    for number, line in prose_lines(path.read_text(encoding="utf-8")):
        for target in LINK.findall(INLINE_CODE.sub("", line)):
            if target and not EXTERNAL_SCHEME.match(target):
                links.append((number, target))
    return links


def test_github_anchor_rules():
    assert github_anchor("Phase congruency") == "phase-congruency"
    assert github_anchor("mi_qu (variants `vifb`, `cddfuse`)") == "mi_qu-variants-vifb-cddfuse"
    assert github_anchor("The thesis' pipelines (§2.1)") == "the-thesis-pipelines-21"
    assert github_anchor("piella_q, piella_qw, piella_qe") == "piella_q-piella_qw-piella_qe"
    assert github_anchor("Images, colour & sources") == "images-colour--sources"


def test_headings_in_code_blocks_are_not_anchors(tmp_path):
    page = tmp_path / "page.md"
    page.write_text(
        "# Title\n\n```sh\n# a comment\n```\n\n## `qabf` (copies)\n\n## Title\n", encoding="utf-8"
    )
    assert anchors(page) == {"title", "qabf-copies", "title-1"}


def test_no_citation_outside_the_repository():
    offending = []
    for path in scanned_files():
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
            if EXTERNAL_CITATIONS.search(line):
                offending.append(f"{path.relative_to(ROOT)}:{number}: {line.strip()}")
    assert not offending, "citations of files outside the repository:\n" + "\n".join(offending)


@pytest.mark.parametrize("path", MARKDOWN_FILES, ids=lambda path: str(path.relative_to(ROOT)))
def test_relative_links_resolve(path):
    problems = []
    for number, target in relative_links(path):
        file_part, _, anchor = target.partition("#")
        linked = (path.parent / file_part).resolve() if file_part else path
        where = f"{path.relative_to(ROOT)}:{number}: ({target})"
        if not linked.exists():
            problems.append(f"{where}: no such file")
        elif not linked.is_relative_to(ROOT):
            problems.append(f"{where}: outside the repository")
        elif anchor:
            if linked.suffix != ".md":
                problems.append(f"{where}: an anchor into a file that is not Markdown")
            elif anchor not in anchors(linked):
                problems.append(f"{where}: {linked.name} has no heading with anchor #{anchor}")
    assert not problems, "broken links:\n" + "\n".join(problems)
