"""The README states no measured figure of its own: its campaign table gives each claim's
verdict, and each must be the verdict the committed docs/results.md records for that claim
(written by `furuta campaign --results docs/results.md`, per rig)."""
from __future__ import annotations

import sys

from ros_ws.report.results import sections
from support import ROOT

README_HEADER = "| rig | claim | verdict |"
RESULTS_HEADER = "| claim | paper | this run | verdict |"


def _table(text: str, header: str) -> list[list[str]]:
    """The rows (cells) of the markdown table whose header row is ``header``."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.strip() == header)
    rows = []
    for line in lines[start + 2:]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in line.strip()[1:-1].split(" | ")])
    return rows


def test_every_verdict_the_readme_gives_is_the_committed_results():
    readme = _table((ROOT / "README.md").read_text(), README_HEADER)
    results = sections((ROOT / "docs" / "results.md").read_text())
    assert len(readme) >= 5
    for rig, claim, verdict in readme:
        recorded = {row[0]: row[-1] for row in _table(results[f"campaign-{rig}"],
                                                      RESULTS_HEADER)}
        assert claim in recorded, f"README claim {claim!r} is not in results.md ({rig})"
        assert recorded[claim] == verdict, (rig, claim, recorded[claim], verdict)


def test_a_verdict_that_differs_from_the_results_is_caught(monkeypatch, tmp_path):
    """The check reads the files it is given: a README saying "matches" where the results say
    otherwise fails it."""
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "results.md").write_text(
        "# Results\n\n<!-- section: campaign-paper -->\n## The campaign\n\n"
        f"{RESULTS_HEADER}\n|---|---|---|---|\n| 6.1 a claim | 7.5 s | 9 s | differs (9 / 7.5) |\n")
    rows = [["paper", "6.1 a claim", "matches"]] * 5
    (tmp_path / "README.md").write_text(
        f"{README_HEADER}\n|---|---|---|\n" + "".join(f"| {' | '.join(r)} |\n" for r in rows))
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    try:
        test_every_verdict_the_readme_gives_is_the_committed_results()
    except AssertionError as exc:
        assert "differs" in str(exc)
    else:
        raise AssertionError("a wrong verdict passed")
