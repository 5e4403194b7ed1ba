"""Result reports: ``docs/results/<name>.md``, each written whole by one command.

A report starts with a comment that names the command and carries the SHA-256 of everything
after it, then the title, the command, the machine, the date, a one-line headline and the body.
``check_report`` recomputes the digest, so a hand edit shows; the README's results table is
made from the headlines (``python -m evaluation.reports`` rewrites it; a test checks it).
"""

from __future__ import annotations

import argparse
import datetime
import hashlib
import os
import platform
import re
import sys
from pathlib import Path

from tt_common.resources import package_share

HEADER = re.compile(r"^<!-- Written by `(?P<command>[^`]+)`: do not edit by hand \(a test checks it\)\. "
                    r"body-sha256: (?P<digest>[0-9a-f]{64}) -->\n")
README_START = "<!-- results:start (python -m evaluation.reports; a test checks this copy) -->"
README_END = "<!-- results:end -->"
ORDER = ("paper", "transients", "fields", "goals", "tight", "courses", "trailers", "fullstack", "fullstack-goals", "fullstack-nav2", "fullstack-realtime", "fullstack-record", "faults", "moving", "bench", "step", "rates", "scaling", "route", "start", "stack", "localization", "detection")


def machine() -> str:
    """A one-line description of the machine a report was measured on."""
    model = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return (f"{platform.system()} {platform.machine()}, {os.cpu_count()} cores{', ' + model if model else ''}, "
            f"Python {platform.python_version()}")


def cm(v) -> str:
    """A length [m] as centimetres with one decimal for the report tables; ``-`` for None."""
    return "-" if v is None else f"{100 * v:.1f}"


def reports_dir() -> Path:
    return package_share("docs", "results")


def write_report(name: str, title: str, command: str, headline: str, body: str,
                 directory: Path | None = None) -> Path:
    """Write ``docs/results/<name>.md`` and refresh the README's results table when it is there."""
    directory = Path(directory) if directory is not None else reports_dir()
    directory.mkdir(parents=True, exist_ok=True)
    text = (f"# {title}\n\n"
            f"- command: `{command}`\n- machine: {machine()}\n- date: {datetime.date.today().isoformat()}\n\n"
            f"**Headline:** {headline.strip()}\n\n{body.strip()}\n")
    digest = hashlib.sha256(text.encode()).hexdigest()
    path = directory / f"{name}.md"
    path.write_text(f"<!-- Written by `{command}`: do not edit by hand (a test checks it). body-sha256: {digest} -->\n"
                    + text, encoding="utf-8")
    print(f"wrote {path}")
    readme = directory.parent.parent / "README.md"
    if readme.is_file() and README_START in readme.read_text():
        update_readme_results(readme, directory)
    return path


def check_report(path: Path) -> str | None:
    """None when the report is as its command wrote it; else what is wrong."""
    text = path.read_text(encoding="utf-8")
    match = HEADER.match(text)
    if match is None:
        return f"{path.name}: no 'Written by' header"
    body = text[match.end():]
    if hashlib.sha256(body.encode()).hexdigest() != match["digest"]:
        return f"{path.name}: edited by hand (its body no longer matches body-sha256); rerun `{match['command']}`"
    return None


def headline(path: Path) -> tuple[str, str]:
    """``(title, headline)`` of a report."""
    text = path.read_text(encoding="utf-8")
    title = re.search(r"^# (.+)$", text, re.M).group(1)
    line = re.search(r"^\*\*Headline:\*\* (.+)$", text, re.M).group(1)
    return title, line


def results_table(directory: Path) -> str:
    paths = sorted(Path(directory).glob("*.md"), key=lambda p: (ORDER.index(p.stem) if p.stem in ORDER else 99, p.stem))
    lines = ["| result | headline |", "|---|---|"]
    for p in paths:
        title, line = headline(p)
        lines.append(f"| [{title}](docs/results/{p.name}) | {line} |")
    return "\n".join(lines)


def update_readme_results(readme: Path, directory: Path) -> None:
    text = readme.read_text(encoding="utf-8")
    head, rest = text.split(README_START, 1)
    _, tail = rest.split(README_END, 1)
    readme.write_text(f"{head}{README_START}\n{results_table(directory)}\n{README_END}{tail}", encoding="utf-8")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m evaluation.reports", description="Check the reports and rewrite "
                                     "the README's results table from them.")
    parser.add_argument("--readme", default=str(package_share("README.md")))
    args = parser.parse_args(argv)
    problems = [p for p in (check_report(r) for r in sorted(reports_dir().glob("*.md"))) if p]
    for problem in problems:
        print(problem, file=sys.stderr)
    update_readme_results(Path(args.readme), reports_dir())
    return 1 if problems else 0


if __name__ == "__main__":
    raise SystemExit(main())
