"""The README is a reference (issue 23): short, narrow lines, the set-up commands CI runs, links
that resolve, and no path of anyone's machine in the repository's docs and configs."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"

#: The two set-up commands (install + the main job; install + the tests), verbatim.
INSTALL = ("python3 -m venv .venv && . .venv/bin/activate && pip install -e . && "
           "afford experiment --out runs/paper")
TEST = "python3 -m venv .venv && . .venv/bin/activate && pip install -e '.[test]' && pytest"


def _bash_blocks(text: str) -> list[str]:
    return re.findall(r"^```bash\n(.*?)^```", text, flags=re.M | re.S)


def test_readme_is_short_and_narrow() -> None:
    lines = README.read_text(encoding="utf-8").split("\n")
    assert len(lines) <= 251, f"README.md has {len(lines)} lines (at most 250)"
    wide = [(i, len(x)) for i, x in enumerate(lines, 1) if len(x) > 120]
    assert not wide, f"README.md lines over 120 characters: {wide}"


def test_readme_set_up_commands_are_the_ones_ci_runs() -> None:
    """The README's first two code blocks are the install and the test command; .ci/run installs
    the project the same way (editable, from the checkout) and runs the same test command
    (pytest, as a module, with the default options)."""
    blocks = [b.strip() for b in _bash_blocks(README.read_text(encoding="utf-8"))]
    assert blocks[:2] == [INSTALL, TEST]
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert re.search(r"^pip install --quiet -e \"\.\$\{extras:\+\[\$extras\]\}\"$", ci, re.M)
    assert re.search(r"^python -m pytest -q -p no:cacheprovider$", ci, re.M)
    assert "afford experiment --seeds 1 --out smoke" in ci


def test_readme_links_resolve() -> None:
    text = README.read_text(encoding="utf-8")
    targets = re.findall(r"\]\(([^)#]+)", text)  # Markdown links and images
    targets += re.findall(r"\b((?:docs|configs|bench|tests|afford)/[\w./-]+\.(?:md|py|yaml|png))",
                          text)
    targets += re.findall(r"\b([A-Z]+\.md)\b", text)
    missing = sorted({t for t in targets if not (ROOT / t).exists()})
    assert not missing, f"README.md names files that do not exist: {missing}"


def test_results_page_has_its_generated_part() -> None:
    from afford.report import RESULTS_BEGIN, RESULTS_END

    text = (ROOT / "docs" / "results.md").read_text(encoding="utf-8")
    assert text.count(RESULTS_BEGIN) == 1 and text.count(RESULTS_END) == 1
    assert text.index(RESULTS_BEGIN) < text.index(RESULTS_END)


#: A path on someone's machine: a home, the work folder of a session, a temporary file.
MACHINE_PATH = re.compile(r"(?<![\w.~-])/(?:work|home|Users|root|tmp|mnt|var/folders)/\w")


def test_no_machine_paths_in_docs_and_configs() -> None:
    files = [README, ROOT / "CHANGELOG.md", *sorted((ROOT / "docs").glob("*.md")),
             *sorted((ROOT / "configs").rglob("*.yaml")), *sorted((ROOT / "bench").glob("*.py"))]
    bad = []
    for p in files:
        for i, line in enumerate(p.read_text(encoding="utf-8").split("\n"), 1):
            if MACHINE_PATH.search(line):
                bad.append(f"{p.relative_to(ROOT)}:{i}: {line.strip()[:100]}")
    assert not bad, "machine paths:\n" + "\n".join(bad)
