"""The documents: a short README, reports written by their commands, tables generated from the code."""

from __future__ import annotations

import re

import pytest

from conftest import ROOT
from evaluation.reports import README_END, README_START, check_report, results_table

REPORTS = sorted((ROOT / "docs" / "results").glob("*.md"))


def test_readme_is_short():
    assert len((ROOT / "README.md").read_bytes()) <= 12 * 1024


@pytest.mark.parametrize("path", [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))], ids=lambda p: p.name)
def test_docs_speak_to_users_not_of_history(path):
    text = path.read_text()
    assert not re.search(r"\bissues? #?\d+\b", text, re.I), "issue numbers belong in the CHANGELOG or notes"
    assert not re.search(r"(?<![\w/.-])(I|I'm|I've|we|We|our|Our)\b(?![-.\w/])", text.replace("`", " ")), \
        "no first person in user documents"
    assert not re.search(r"\b(commit|on) [0-9a-f]{7,40}\b", text), "no commit hashes"


def test_there_are_reports_and_each_is_as_its_command_wrote_it():
    assert {p.stem for p in REPORTS} >= {"paper", "fields", "fullstack", "faults", "bench"}
    problems = [problem for problem in (check_report(p) for p in REPORTS) if problem]
    assert problems == []


def test_a_hand_edit_of_a_report_is_caught(tmp_path):
    copy = tmp_path / REPORTS[0].name
    copy.write_text(REPORTS[0].read_text().replace("|", "| ", 1))
    assert check_report(copy) is not None and "edited by hand" in check_report(copy)


def test_the_readme_results_table_is_made_from_the_reports():
    readme = (ROOT / "README.md").read_text()
    block = readme.split(README_START, 1)[1].split(README_END, 1)[0].strip()
    assert block == results_table(ROOT / "docs" / "results"), "run: python -m evaluation.reports"
    for p in REPORTS:
        assert f"(docs/results/{p.name})" in block


def test_every_readme_and_docs_link_resolves():
    for doc in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for target in re.findall(r"\]\(([^)#]+)\)", doc.read_text()):
            if target.startswith(("http://", "https://")):
                continue
            assert (doc.parent / target).exists(), (doc.name, target)
