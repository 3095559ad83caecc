"""The documentation stands on its own: a short README, links that resolve, no references outside the
repository, and a bundled SDH scene that opens alone."""

from __future__ import annotations

import re
from pathlib import Path

import mujoco
import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
README_MAX_LINES = 150
README_MAX_WIDTH = 110
LINKED_PAGES = sorted([README, ROOT / "models" / "README.md", ROOT / "models" / "sdh" / "README.md",
                       *(ROOT / "docs").rglob("*.md")])

# [text](target) and ![alt](target); the target ends at the first space or closing parenthesis
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s[^)]*)?\)")
FENCE = re.compile(r"^```.*?^```", re.S | re.M)
# Text that points outside the repository: the design notes, the shared folder, issue numbers. A hex
# colour (three or six hex digits, as CSS writes them) is not an issue number.
OUTSIDE_REFERENCE = re.compile(r"DESIGN\.md|\.\./shared|\b[Ii]ssues?[ -]#?\d|(?<![\w&#])#\d{1,3}(?![\w;])")
TEXT_SUFFIXES = {".md", ".py", ".yaml", ".yml", ".xml", ".toml", ".txt", ".cfg", ".ini", ""}
SCANNED = ("README.md", "Makefile", "pyproject.toml", "quatgrasp", "tests", "docs", "models", "configs",
           "examples", ".ci")


def slug(heading: str) -> str:
    """GitHub's anchor for a Markdown heading: lower case, punctuation but _ and - dropped, spaces to hyphens."""
    text = re.sub(r"[`*]", "", heading.strip().lower())
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(page: Path) -> set[str]:
    """The anchors of every heading of a Markdown page (code blocks skipped)."""
    text = FENCE.sub("", page.read_text())
    return {slug(line.lstrip("#")) for line in text.splitlines() if re.match(r"#{1,6} ", line)}


def relative_links(page: Path) -> list[str]:
    """Link targets of a page that are neither web addresses nor mail (code blocks skipped)."""
    text = FENCE.sub("", page.read_text())
    return [t for t in LINK.findall(text) if not re.match(r"[a-z][a-z0-9+.-]*:", t)]


def test_readme_is_short_and_narrow():
    lines = README.read_text().splitlines()
    assert len(lines) <= README_MAX_LINES
    wide = [(number, len(line)) for number, line in enumerate(lines, 1) if len(line) > README_MAX_WIDTH]
    assert not wide, f"README.md lines wider than {README_MAX_WIDTH} characters: {wide}"


@pytest.mark.parametrize("page", LINKED_PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_points_at_an_existing_file_and_heading(page):
    broken = []
    for target in relative_links(page):
        path, _, anchor = target.partition("#")
        file = (page.parent / path).resolve() if path else page
        if not file.exists():
            broken.append(f"{target}: no file {file}")
        elif anchor and file.suffix == ".md" and anchor not in anchors(file):
            broken.append(f"{target}: no heading '{anchor}' in {file.name}")
    assert not broken, f"{page.relative_to(ROOT)}: " + "; ".join(broken)


def test_the_link_checker_finds_a_broken_link(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("# Title\n\n[ok](#title) [gone](missing.md) [web](https://example.org)\n"
                    "```\n[in code](nowhere.md)\n```\n")
    assert relative_links(page) == ["#title", "missing.md"]
    assert anchors(page) == {"title"}
    assert slug("Grasp simulation: speed and outcomes per object") == "grasp-simulation-speed-and-outcomes-per-object"
    assert slug("`run_state`: one run's files") == "run_state-one-runs-files"


EXPLANATION_PAGES = ["design", "architecture", "quality", "physics", "kinematic", "optimizers", "search", "study",
                     "pans", "performance"]
EXPLANATION_MAX_LINES = 300
# Prose that dates a section or names the sittings that produced it: an ISO date, or a work session. Code
# (fenced blocks and `inline` spans) is exempt, where a class or a variable may be called a session.
DATED = re.compile(r"\b20\d\d-[01]\d-[0-3]\d\b|\bsessions?\b", re.I)
INLINE_CODE = re.compile(r"`[^`\n]*`")


def prose_lines(page: Path) -> list[tuple[int, str]]:
    """(line number, text) of a Markdown page outside fenced blocks, inline code blanked out."""
    lines, inside = [], False
    for number, line in enumerate(page.read_text().splitlines(), 1):
        if line.strip().startswith("```"):
            inside = not inside
            continue
        if not inside:
            lines.append((number, INLINE_CODE.sub("", line)))
    return lines


@pytest.mark.parametrize("name", EXPLANATION_PAGES)
def test_an_explanation_page_is_at_most_300_lines(name):
    page = ROOT / "docs" / f"{name}.md"
    assert len(page.read_text().splitlines()) <= EXPLANATION_MAX_LINES, f"{page.name} is too long"


@pytest.mark.parametrize("page", [README, *sorted((ROOT / "docs").rglob("*.md"))],
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_docs_describe_the_project_as_it_is_not_the_dates_and_sessions_that_made_it(page):
    hits = [f"{number}: {match.group(0)}" for number, line in prose_lines(page) if (match := DATED.search(line))]
    assert not hits, f"{page.relative_to(ROOT)}: " + "; ".join(hits)


@pytest.mark.parametrize("line, found", [
    ("## Results version 2 (2026-12-15)", True), ("measured in session 10", True), ("Sessions differ", True),
    ("`RunSession` holds a rim point", False), ("seed 2026 and budget 300", False), ("version 12-15", False),
])
def test_the_dated_pattern_finds_dates_and_sessions_but_not_code(tmp_path, line, found):
    page = tmp_path / "page.md"
    page.write_text(f"# Title\n\n{line}\n```\nsession = 1  # 2026-12-15\n```\n")
    assert bool(prose_lines(page) and any(DATED.search(text) for _, text in prose_lines(page))) is found


def _scanned_files() -> list[Path]:
    files = []
    for name in SCANNED:
        path = ROOT / name
        candidates = [path] if path.is_file() else sorted(p for p in path.rglob("*") if p.is_file())
        files += [p for p in candidates if p.suffix in TEXT_SUFFIXES and "__pycache__" not in p.parts]
    return files


def test_no_file_cites_a_document_outside_the_repository_or_an_issue_number():
    hits = []
    for path in _scanned_files():
        try:
            text = path.read_text()
        except UnicodeDecodeError:
            continue
        for number, line in enumerate(text.splitlines(), 1):
            match = OUTSIDE_REFERENCE.search(line)
            if match:
                hits.append(f"{path.relative_to(ROOT)}:{number}: {match.group(0)}")
    assert not hits, "references outside the repository: " + "; ".join(hits)


# Examples assembled from parts, so that this file does not itself contain what it looks for.
HASH, DESIGN = "#", "DESIGN" + ".md"


@pytest.mark.parametrize("line, found", [
    (f"see {DESIGN} section 4", True), ("as in ../" + "shared/notes", True), ("issue" + " 3's criterion", True),
    ("Issue" + " 6 budgets", True), (f"fixed in {HASH}12", True),
    (f"color: {HASH}555;", False), (f"background: {HASH}e8f5e9;", False), (f"'{HASH}2e7d32'", False),
    (f"{HASH} a comment", False),
])
def test_the_reference_pattern_tells_issue_numbers_from_colours(line, found):
    assert bool(OUTSIDE_REFERENCE.search(line)) is found


def test_the_sdh_scene_opens_alone_and_every_preset_opens_in_it():
    scene = ROOT / "models" / "sdh" / "scene.xml"
    model = mujoco.MjModel.from_xml_path(str(scene))
    floor = model.geom("floor")
    assert int(floor.type[0]) == int(mujoco.mjtGeom.mjGEOM_PLANE)
    assert model.nlight >= 1 and model.nu == 7
    presets = yaml.safe_load((scene.parent / "gripper.yaml").read_text())["presets"]
    for name, preset in presets.items():
        data = mujoco.MjData(model)
        for actuator, target in preset["open"].items():
            data.ctrl[model.actuator(actuator).id] = target
        mujoco.mj_step(model, data, nstep=int(1.5 / model.opt.timestep))
        reached = {a: float(data.qpos[model.jnt_qposadr[model.actuator_trnid[model.actuator(a).id, 0]]])
                   for a in preset["open"]}
        off = {a: round(reached[a] - t, 3) for a, t in preset["open"].items() if abs(reached[a] - t) > 0.05}
        assert np.all(np.isfinite(data.qpos)) and not off, f"preset {name}: joints short of the open pose {off}"
