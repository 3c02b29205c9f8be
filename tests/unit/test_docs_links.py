"""The project stands on its own: every citation points to a page that ships.

Oracles: the repository tree itself (a cited file must exist in it) and GitHub's rule for heading
anchors (lowercase; punctuation other than '-' and '_' dropped; spaces to '-'; a repeated heading
gets '-1', '-2', ...). Exact: one broken reference fails the test and is named in the message.
"""
from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
THIS = Path(__file__).resolve()

# Where the checks look: what ships (src, docs, README, examples) and what cites it (tests,
# benchmarks).
SCANNED = ("src", "docs", "README.md", "examples", "benchmarks", "tests")
TEXT_SUFFIXES = {".py", ".md", ".toml", ".txt", ".cfg", ".ini", ".yaml", ".yml", ".sh", ".html", ".rst"}

# Design notes outside the repository, which users cannot open. The pattern is assembled from
# pieces so that this file does not match it.
OUTSIDE = re.compile("|".join([r"\b" + "MODEL" + r"\.md", r"\b" + "VEHICLE" + r"\.md",
                               r"\.\./" + "shared", r"\bshared/(?:model|design|paper)/"]))
# A repository path to a Markdown page, optionally with an anchor: docs/theory/piston.md#friction.
DOCS_REFERENCE = re.compile(r"(?<![\w/.-])(docs/[\w./-]*?\.md)(?:#([\w-]+))?")
# Relative Markdown links in .md files: [text](target).
MARKDOWN_LINK = re.compile(r"\]\(([^()\s]+)\)")
# A repository path named in a Markdown page: `src/alpc/model/reference.py`, `tests/unit/`.
REPO_PATH = re.compile(r"(?<![\w/.~-])((?:src|tests|benchmarks|examples)/[\w./-]*[\w/])")
FENCE = re.compile(r"^\s*(```|~~~)")
HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")


def github_anchor(heading: str) -> str:
    """GitHub's anchor of a heading text: lowercase, drop punctuation except '-' and '_', spaces to '-'."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # a link in a heading keeps its text
    text = text.strip().lower()
    text = "".join(ch for ch in text if ch.isalnum() or ch in " -_")
    return text.replace(" ", "-")


def anchors_of(markdown: str) -> set[str]:
    """All heading anchors of a Markdown text, outside fenced code blocks, with GitHub's -1, -2
    suffixes for repeated headings."""
    seen: dict[str, int] = {}
    anchors = set()
    in_fence = False
    for line in markdown.splitlines():
        if FENCE.match(line):
            in_fence = not in_fence
            continue
        match = None if in_fence else HEADING.match(line)
        if match:
            base = github_anchor(match.group(2))
            count = seen.get(base, 0)
            seen[base] = count + 1
            anchors.add(base if count == 0 else f"{base}-{count}")
    return anchors


def scanned_files(root: Path, skip: set[Path] = frozenset()):
    for name in SCANNED:
        top = root / name
        paths = [top] if top.is_file() else sorted(top.rglob("*")) if top.is_dir() else []
        for path in paths:
            if (path.is_file() and path.suffix in TEXT_SUFFIXES and path.resolve() not in skip
                    and "__pycache__" not in path.parts and ".egg-info" not in str(path)):
                yield path


def outside_citations(root: Path, skip: set[Path] = frozenset()) -> list[str]:
    """Every line of the scanned files that cites a file outside the repository."""
    found = []
    for path in scanned_files(root, skip):
        for number, line in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
            if OUTSIDE.search(line):
                found.append(f"{path.relative_to(root)}:{number}: {line.strip()}")
    return found


def broken_references(root: Path, skip: set[Path] = frozenset()) -> list[str]:
    """Every docs/...md[#anchor] reference, every relative Markdown link in a .md file, and every
    repository path (src/..., tests/..., benchmarks/..., examples/...) named in a .md file, whose
    file or heading anchor does not exist."""
    cache: dict[Path, set[str] | None] = {}

    def anchors(page: Path):
        if page not in cache:
            cache[page] = anchors_of(page.read_text(encoding="utf-8")) if page.is_file() else None
        return cache[page]

    def check(where: str, page: Path, anchor: str | None, text: str, problems: list[str]):
        found = anchors(page) if page.suffix == ".md" else (set() if page.exists() else None)
        if found is None:
            problems.append(f"{where}: {text}: no file {page.relative_to(root) if page.is_relative_to(root) else page}")
        elif anchor and page.suffix == ".md" and anchor not in found:
            problems.append(f"{where}: {text}: no heading with anchor #{anchor} in {page.relative_to(root)}")

    problems: list[str] = []
    for path in scanned_files(root, skip):
        lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
        in_fence = False
        for number, line in enumerate(lines, 1):
            where = f"{path.relative_to(root)}:{number}"
            for match in DOCS_REFERENCE.finditer(line):
                check(where, root / match.group(1), match.group(2), match.group(0), problems)
            if path.suffix != ".md":
                continue
            if FENCE.match(line):
                in_fence = not in_fence
            if in_fence:
                continue
            for match in REPO_PATH.finditer(line):
                if "*" not in match.group(1) and not (root / match.group(1)).exists():
                    problems.append(f"{where}: {match.group(1)}: no such file or folder in the repository")
            for match in MARKDOWN_LINK.finditer(line):
                target = match.group(1)
                if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # http:, https:, mailto:
                    continue
                file_part, _, anchor = target.partition("#")
                page = (path.parent / file_part).resolve() if file_part else path.resolve()
                if file_part.endswith("/") or page.is_dir():
                    if not page.is_dir():
                        problems.append(f"{where}: {target}: no folder")
                    continue
                check(where, page, anchor or None, target, problems)
    return problems


def test_no_citation_points_outside_the_repository():
    """Oracle: the tree. No file of src, docs, README, examples, benchmarks or tests cites the
    design notes kept outside the repository (the model and vehicle notes, the shared folder); they must
    cite docs/theory/<page>.md#anchor instead. Exact: zero lines."""
    found = outside_citations(ROOT)
    assert not found, "citations of files users cannot open:\n" + "\n".join(found)


def test_every_docs_reference_and_markdown_link_resolves():
    """Oracle: the tree and GitHub's anchor rule. Every docs/...md#anchor in the scanned files,
    and every relative link in a Markdown page, names an existing file and, with an anchor, a
    heading of that page; every source path a Markdown page names exists. Exact: zero broken
    references."""
    problems = broken_references(ROOT, skip={THIS})
    assert not problems, "broken references:\n" + "\n".join(problems)


def test_the_theory_manual_is_cited_with_anchors():
    """Oracle: the count of references in the tree. The code and the parameter sets cite the
    theory pages with section anchors (there are well over 100 such citations), so the reference
    check above has something to check."""
    cited = 0
    for path in scanned_files(ROOT, skip={THIS}):
        cited += len([m for m in DOCS_REFERENCE.finditer(path.read_text(encoding="utf-8", errors="replace"))
                      if m.group(1).startswith("docs/theory/") and m.group(2)])
    assert cited > 100


def test_github_anchor_rule():
    """Oracle: GitHub's heading anchors, worked by hand: lowercase, punctuation other than '-'
    and '_' dropped, spaces to '-', repeated headings numbered. Exact strings."""
    assert github_anchor("Equations (SI; p_u gauge)") == "equations-si-p_u-gauge"
    assert github_anchor("The paper's claims") == "the-papers-claims"
    assert github_anchor("Derived quantities (`src/alpc/model/derived.py`)") == "derived-quantities-srcalpcmodelderivedpy"
    assert github_anchor("Notes (see `index.md`)") == "notes-see-indexmd"
    assert github_anchor("Mapping to the paper's equations (1)-(11)") == "mapping-to-the-papers-equations-1-11"
    text = "# Title\n\n## Parameters\n\n```text\n# not a heading\n```\n\n## Parameters\n"
    assert anchors_of(text) == {"title", "parameters", "parameters-1"}


def test_the_checks_find_each_kind_of_broken_reference(tmp_path):
    """Oracle: a made-up tree with one defect of each kind: a citation of the outside design
    notes, a reference to a missing page, one to a missing anchor, a broken relative link and a
    stale source path.
    Each is reported once; the good references are not. Exact."""
    theory = tmp_path / "docs" / "theory"
    theory.mkdir(parents=True)
    (theory / "page.md").write_text("# Page\n\n## Good section\n\nSee [other](missing.md) and "
                                    "[here](#good-section) and [there](page.md#no-such).\n"
                                    "Code: `src/mod.py`, `src/gone.py`.\n")
    (tmp_path / "src").mkdir()
    outside = "MODEL" + ".md 3.7"
    (tmp_path / "src" / "mod.py").write_text(
        f'"""Cites {outside} and docs/theory/page.md#good-section."""\n'
        "# docs/theory/gone.md#x and docs/theory/page.md#bad-anchor\n")
    assert outside_citations(tmp_path) == [f'src/mod.py:1: """Cites {outside} and docs/theory/page.md#good-section."""']
    problems = broken_references(tmp_path)
    assert len(problems) == 5, problems
    assert any("src/gone.py" in p for p in problems)
    assert any("missing.md" in p and "no file" in p for p in problems)
    assert any("#no-such" in p for p in problems)
    assert any("gone.md" in p and "no file" in p for p in problems)
    assert any("#bad-anchor" in p for p in problems)
