"""The manual (README.md, CONTRIBUTING.md, docs/) as a reader meets it: the site builds without a
warning, every relative link and anchor resolves, every `cpt` command shown exists, and the package
graph it draws is the package.xml files'.

ROS-free: `cpt`'s parser is built (``cli.main.build_parser``), never run, so no DDS starts.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from cpt_bringup.cli.main import build_parser

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = [ROOT / "README.md", ROOT / "CONTRIBUTING.md", *sorted(DOCS.glob("*.md"))]

FENCE = re.compile(r"^(```|~~~)(?P<info>[\w-]*).*?^\1[ \t]*$", re.S | re.M)
CODE_SPAN = re.compile(r"(`+)(?P<code>.+?)\1", re.S)
LINK = re.compile(r"!?\[(?:[^\]\[]|\[[^\]]*\])*\]\((?P<target>[^)\s]+)(?:\s+\"[^\"]*\")?\)")
HEADING = re.compile(r"^(#{1,6})[ \t]+(?P<title>.+?)[ \t]*#*[ \t]*$", re.M)
#: a `cpt` invocation: `cpt`, `.venv/bin/cpt` or `$ cpt` at the start of a shell command
CPT = re.compile(r"^(?:\$\s+)?(?:[A-Z_][A-Z0-9_]*=\S*\s+)*(?:\.venv/bin/)?cpt(?=\s|$)")
FLAG = re.compile(r"(?<![\w-])--[a-z][a-z0-9-]*")
SHELLS = {"bash", "sh", "console", "shell"}


def _need_mkdocs():
    """mkdocs comes from the venv (requirements.txt); without it the test fails, it never skips."""
    missing = [m for m in ("mkdocs", "material", "markdown") if importlib.util.find_spec(m) is None]
    if missing:
        pytest.fail(f"{', '.join(missing)} not installed in {sys.prefix}: run `make setup`", pytrace=False)


def _prose(text: str) -> str:
    """The page without its fenced blocks (links and headings inside code are not links)."""
    return FENCE.sub("", text)


def _plain(title: str) -> str:
    """A heading's text as rendered: no code ticks, emphasis or link targets."""
    title = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", title)
    return re.sub(r"[`*]", "", title).strip()


def github_slug(title: str) -> str:
    """GitHub's anchor of a heading (the README and a page read on GitHub)."""
    return re.sub(r"[^\w\- ]", "", _plain(title).lower()).replace(" ", "-")


def mkdocs_slug(title: str) -> str:
    """The site's anchor of a heading (Python-Markdown's toc, which mkdocs uses)."""
    _need_mkdocs()
    from markdown.extensions.toc import slugify

    return slugify(_plain(title), "-")


def anchors(text: str, slug) -> set[str]:
    out: set[str] = set()
    for m in HEADING.finditer(_prose(text)):
        base = slug(m.group("title"))
        a, n = base, 0
        while a in out:  # a repeated heading gets a suffix (both renderers count from 1)
            n += 1
            a = f"{base}{'-' if slug is github_slug else '_'}{n}"
        out.add(a)
    return out


def broken_links(page: Path, text: str) -> list[str]:
    """Every relative link or image of ``page`` whose file, or whose #anchor (checked as GitHub and, in
    docs/, as the site render it), does not exist."""
    bad = []
    for m in LINK.finditer(CODE_SPAN.sub("", _prose(text))):
        target = m.group("target")
        if re.match(r"^[a-z][a-z0-9+.-]*:", target):
            continue  # https:, mailto:, ws: — outside the repository
        path, _, anchor = target.partition("#")
        dest = (page.parent / path).resolve() if path else page
        if not dest.exists():
            bad.append(f"{page.relative_to(ROOT)}: {target}: no such file")
            continue
        if anchor and dest.suffix == ".md":
            body = dest.read_text()
            slugs = [github_slug] + ([mkdocs_slug] if dest.parent == DOCS else [])
            for slug in slugs:
                if anchor not in anchors(body, slug):
                    bad.append(f"{page.relative_to(ROOT)}: {target}: no heading with anchor #{anchor}"
                               f" ({slug.__name__.replace('_slug', '')})")
                    break
    return bad


def commands(text: str) -> list[str]:
    """The `cpt` command lines of a page: each shell command in a bash/sh/console block (a console
    block's `$ ` lines only; `\\` continuations joined) and each inline code span that starts with `cpt `."""
    out = []
    for m in FENCE.finditer(text):
        if m.group("info") not in SHELLS:
            continue
        body = re.sub(r"\\\n\s*", " ", m.group(0).split("\n", 1)[1].rsplit("\n", 1)[0])
        for line in body.splitlines():
            line = line.strip()
            if m.group("info") == "console" and not line.startswith("$ "):
                continue  # output
            for part in re.split(r"\s(?:&&|\|\||;|\||&)\s|\s&$", line.removeprefix("$ ")):
                if CPT.match(part.strip()):
                    out.append(part.strip())
    for m in CODE_SPAN.finditer(FENCE.sub("", text)):
        code = m.group("code").strip()
        if CPT.match(code) and " " in code:
            out.append(code)
    return out


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    acts = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return acts[0].choices if acts else {}


def unknown_in(command: str, parser: argparse.ArgumentParser) -> list[str]:
    """What ``command`` names that ``cpt``'s parser does not have: a sub-command (followed into
    `cpt bag SUB`) or a `--flag` of that sub-command. Placeholders (`COMMAND`, `...`) are not names."""
    try:
        words = shlex.split(CPT.sub("cpt", command, count=1), comments=True)[1:]
    except ValueError:  # an unbalanced quote in a synopsis: its words, unquoted
        words = command.split()[1:]
    p, path = parser, ["cpt"]
    while words and re.fullmatch(r"[a-z][a-z-]*", words[0]) and _subparsers(p):
        if words[0] not in _subparsers(p):
            return [f"`{' '.join(path)} {words[0]}`: no such sub-command"]
        p = _subparsers(p)[words[0]]
        path.append(words.pop(0))
    flags = {f for w in words for f in FLAG.findall(w.split("=", 1)[0] if w.startswith("--") else w)}
    return [f"`{' '.join(path)} {f}`: no such flag" for f in sorted(flags - set(p._option_string_actions))]


def test_every_page_builds_without_a_warning(tmp_path):
    _need_mkdocs()
    r = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site"),
                        "--config-file", str(ROOT / "mkdocs.yml")], cwd=ROOT, capture_output=True, text=True,
                       env={**os.environ, "NO_MKDOCS_2_WARNING": "1"})
    assert r.returncode == 0 and "WARNING" not in r.stderr, r.stderr
    built = {p.stem for p in (tmp_path / "site").glob("*.html")}
    assert {p.stem for p in DOCS.glob("*.md")} <= built, "a docs/ page is not in the site"


def test_every_relative_link_and_anchor_resolves():
    bad = [b for page in PAGES for b in broken_links(page, page.read_text())]
    assert not bad, "\n".join(bad)


def test_every_cpt_command_shown_names_a_subcommand_and_flags_that_exist():
    parser = build_parser()
    shown = {page: commands(page.read_text()) for page in PAGES}
    bad = [f"{page.relative_to(ROOT)}: {u}  in: {c}" for page, cs in shown.items() for c in cs
           for u in unknown_in(c, parser)]
    assert not bad, "\n".join(bad)
    # the parse found what is there: the quick start, the command table, the vehicle's launch
    assert len(shown[ROOT / "README.md"]) >= 7 and len(shown[DOCS / "missions.md"]) >= 30
    assert any("--no-sim" in c and "--remap" in c for c in shown[DOCS / "vehicle.md"])


def test_the_checks_catch_a_broken_link_an_unknown_anchor_a_subcommand_and_a_flag():
    """The checkers are not vacuous: each kind of mistake is reported."""
    page = DOCS / "index.md"
    text = ("[a](missing.md) [b](graph.md#no-such-heading) [c](graph.md#lockstep) [d](https://example.org)\n"
            "```sh\ncpt launch --seed 1 --no-such-flag\ncpt nosuch --json\n```\n"
            "and `cpt bag info BAG.mcap --quik`, `cpt view --port 8765 --viz` inline.\n")
    bad = broken_links(page, text)
    assert len(bad) == 2 and "missing.md" in bad[0] and "no-such-heading" in bad[1], bad
    parser = build_parser()
    found = {c: unknown_in(c, parser) for c in commands(text)}
    assert list(found) == ["cpt launch --seed 1 --no-such-flag", "cpt nosuch --json", "cpt bag info BAG.mcap --quik",
                           "cpt view --port 8765 --viz"]
    assert found["cpt launch --seed 1 --no-such-flag"] == ["`cpt launch --no-such-flag`: no such flag"]
    assert found["cpt nosuch --json"] == ["`cpt nosuch`: no such sub-command"]
    assert found["cpt bag info BAG.mcap --quik"] == ["`cpt bag info --quik`: no such flag"]
    assert found["cpt view --port 8765 --viz"] == []


def test_the_package_graph_of_the_manual_is_the_package_xml_files():
    text = (DOCS / "how-cpt-is-built.md").read_text().split("## The package graph")[1].split("\n## ")[0]
    drawn = {m.group(1): set(re.findall(r"`(cpt_\w+)`", m.group(2)))
             for m in re.finditer(r"^\| `(cpt_\w+)` \| ([^|]*) \|", text, re.M)}
    declared = {}
    for xml in sorted((ROOT / "src").glob("*/package.xml")):
        deps = re.findall(r"<(?:depend|build_depend|exec_depend)>(cpt_\w+)</", xml.read_text())
        declared[xml.parent.name] = set(deps)
    assert drawn == declared
