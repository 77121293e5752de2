"""The documentation holds together: relative links resolve, every command is documented, the README stays short."""

import argparse
import re
from pathlib import Path

from tasksuccess.cli import build_parser

ROOT = Path(__file__).parents[1]
DOCS = ROOT / "docs"
README_LIMIT = 220  # lines: the README is a front door; the rest lives in docs/

# [text](target) and ![alt](target); the target ends at whitespace or ")" (an optional "title" may follow).
LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
FENCE = re.compile(r"^(```|~~~).*?^\1", re.S | re.M)


def pages() -> list[Path]:
    return [ROOT / "README.md", ROOT / "CHANGELOG.md", *sorted(DOCS.glob("*.md"))]


def relative_links(page: Path) -> list[str]:
    """The relative link targets of a Markdown page, anchors stripped (code blocks are not read)."""
    text = FENCE.sub("", page.read_text(encoding="utf-8"))
    found = []
    for target in LINK.findall(text):
        if re.match(r"[a-z][a-z0-9+.-]*:", target, re.I) or target.startswith("#"):
            continue  # http:, https:, mailto: ... and links within the page
        found.append(target.split("#", 1)[0])
    return found


def broken_links(page: Path) -> list[str]:
    return [target for target in relative_links(page) if not (page.parent / target).exists()]


def commands(parser: argparse.ArgumentParser, prefix: str = "tasksuccess") -> list[str]:
    """Every command and subcommand of the parser, as a user types it."""
    found = []
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, subparser in action.choices.items():
                found.append(f"{prefix} {name}")
                found.extend(commands(subparser, f"{prefix} {name}"))
    return found


def test_the_pages_exist():
    for name in ["README", "command-line", "labelling", "python", "rewards-and-rl", "inference-and-export", "models",
                 "training", "decisions", "evaluation", "experiments", "data-formats", "bad-input", "architecture",
                 "extending", "glossary"]:
        assert (DOCS / f"{name}.md").is_file(), name
    assert (ROOT / "CHANGELOG.md").is_file()


def test_every_relative_link_resolves():
    broken = {str(page.relative_to(ROOT)): broken_links(page) for page in pages()}
    assert not {page: targets for page, targets in broken.items() if targets}


def test_the_link_check_sees_links(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("[here](page.md) ![figure](gone.png) [there](missing.md#part) [web](https://example.org)\n"
                    "[anchor](#part) [mail](mailto:a@b.c)\n```\n[in code](nowhere.md)\n```\n")
    assert broken_links(page) == ["gone.png", "missing.md"]
    assert len(relative_links(ROOT / "README.md")) >= 10  # the README links to the docs pages


def test_every_command_is_on_the_command_line_page():
    found = commands(build_parser())
    assert "tasksuccess train" in found and "tasksuccess experiment run" in found
    page = (DOCS / "command-line.md").read_text(encoding="utf-8")
    assert [command for command in found if command not in page] == []


def test_the_readme_is_a_front_door():
    lines = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    assert len(lines) <= README_LIMIT
