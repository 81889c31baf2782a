"""The documentation: docs/USAGE.md's options tables are the parameter
table's (`make docs` regenerates them from build/apq_params.json), and every
relative link and #anchor in the repository's .md files leads somewhere."""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from apq_tools.cli import build_parser
from apq_tools.docs_options import BEGIN, END, USAGE, render
from apq_tools.params import _load, params_path
from conftest import HOST_TOOLS, REPO

pytestmark = pytest.mark.sanitize_skip(reason="Python only (the docs' tables and links)")

SKIP_DIRS = {"build", "runs", ".venv", ".git", "node_modules", "__pycache__", ".pytest_cache"}


def params_of(path: Path):
    if not path.exists():
        pytest.fail(f"{path} is missing: run `make build` first (make test-python does)")
    return _load(path.resolve())


def regenerated(params_file: Path, text: str) -> str:
    params = params_of(params_file)
    return render(REPO, params, build_parser(params), text)


def test_the_committed_options_tables_are_the_parameter_tables():
    text = (REPO / USAGE).read_text()
    assert BEGIN in text and END in text
    assert regenerated(params_path(REPO), text) == text, "docs/USAGE.md's options tables are stale: run `make docs`"


def test_a_changed_default_makes_the_committed_tables_stale(tmp_path):
    """A default edited in (a copy of) the exported parameter table must show in the
    regenerated tables, so the check above cannot pass with a stale file."""
    doc = json.loads(params_path(REPO).read_text()) if params_path(REPO).exists() else None
    if doc is None:
        pytest.fail("build/apq_params.json is missing: run `make build` first")
    (trials,) = [p for p in doc["params"] if p["id"] == "TRIALS"]
    assert trials["default"] != 12345
    trials["default"] = 12345
    changed = tmp_path / "apq_params.json"
    changed.write_text(json.dumps(doc))
    text = (REPO / USAGE).read_text()
    new = regenerated(changed, text)
    assert new != text
    assert "| `TRIALS` | `--trials` | `12345` |" in new
    assert "| `TRIALS` | `--trials` | `12345` |" not in text


def test_docs_options_check_fails_on_an_edited_table_and_rewrites_it(tmp_path):
    usage = tmp_path / "USAGE.md"
    text = (REPO / USAGE).read_text()
    row = next(line for line in text.splitlines() if line.startswith("| `SEED` |"))
    usage.write_text(text.replace(row, row.replace("| `1` |", "| `2` |", 1)))
    env = dict(os.environ, PYTHONPATH=str(HOST_TOOLS))

    def tool(*args):
        return subprocess.run([sys.executable, "-m", "apq_tools", "docs-options", *args, "--repo", str(REPO)],
                              capture_output=True, text=True, env=env, timeout=60)
    stale = tool(str(usage), "--check")
    assert stale.returncode == 1 and "stale" in stale.stderr
    assert tool(str(usage)).returncode == 0
    assert usage.read_text() == text
    assert tool(str(usage), "--check").returncode == 0


# ---- links --------------------------------------------------------------------

def markdown_files() -> list[Path]:
    found = []
    for root, dirs, files in os.walk(REPO):
        dirs[:] = sorted(d for d in dirs if d not in SKIP_DIRS)
        found += [Path(root) / f for f in sorted(files) if f.endswith(".md")]
    return found


def prose(text: str) -> str:
    """The text outside fenced code blocks and inline code spans, where links are links."""
    text = re.sub(r"^(```|~~~).*?^\1[^\n]*$", "", text, flags=re.M | re.S)
    return re.sub(r"(`+)(?:(?!\1).)+?\1", "", text, flags=re.S)


def github_anchor(heading: str) -> str:
    """GitHub's id of a heading: the text of links and code kept, lowercase,
    punctuation dropped, spaces to '-'."""
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)
    text = re.sub(r"<[^>]+>", "", text).strip().lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(path: Path) -> set[str]:
    text = re.sub(r"^(```|~~~).*?^\1[^\n]*$", "", path.read_text(), flags=re.M | re.S)
    seen: dict[str, int] = {}
    out = set()
    for m in re.finditer(r"^#{1,6}[ \t]+(.+?)[ \t#]*$", text, flags=re.M):
        base = github_anchor(m.group(1))
        n = seen.get(base, 0)
        seen[base] = n + 1
        out.add(base if n == 0 else f"{base}-{n}")
    out |= set(re.findall(r"<a\s+(?:name|id)=\"([^\"]+)\"", text))
    return out


def links(path: Path):
    for m in re.finditer(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)", prose(path.read_text())):
        yield m.group(1)


def test_github_anchor_rules():
    assert github_anchor("What `make sim-run` does") == "what-make-sim-run-does"
    assert github_anchor('The buses: who hears what') == "the-buses-who-hears-what"
    assert github_anchor("The sparse Q store (`QSTORE=sparse`)") == "the-sparse-q-store-qstoresparse"
    assert github_anchor("16-bit Q values (`QBITS=16`, `APQ_Q_BITS=16`)") == "16-bit-q-values-qbits16-apq_q_bits16"


def test_every_relative_link_and_anchor_in_the_markdown_files_exists():
    files = markdown_files()
    assert REPO / "README.md" in files and REPO / USAGE in files
    broken = []
    for md in files:
        for target in links(md):
            if re.match(r"[a-zA-Z][a-zA-Z0-9+.-]*:", target):  # http:, https:, mailto:
                continue
            path, _, anchor = target.partition("#")
            dest = (md.parent / path).resolve() if path else md
            where = f"{md.relative_to(REPO)}: ({target})"
            if not dest.exists():
                broken.append(f"{where}: no such file")
            elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
                broken.append(f"{where}: no heading #{anchor} in {dest.relative_to(REPO)}")
    assert not broken, "broken links:\n" + "\n".join(broken)


def test_the_link_check_sees_a_broken_link_and_anchor(tmp_path):
    md = tmp_path / "a.md"
    md.write_text("# Title here\n\n[ok](#title-here) [bad](#no-such) `[code](#not-a-link)`\n"
                  "```\n[fenced](#not-a-link-either)\n```\n")
    assert list(links(md)) == ["#title-here", "#no-such"]
    assert anchors(md) == {"title-here"}


def test_the_signing_example_is_right_and_the_third_party_snippet_signs_it(types):
    """lcmtypes/README.md, "Signed messages": the worked example is what apq_tools.sign computes, and the
    hashlib-only snippet for a third-party robot, run as written, makes the same trailer and opens it."""
    from apq_tools import sign
    from apq_tools.repo import fnv1a32

    text = (REPO / "lcmtypes" / "README.md").read_text()
    start, end = text.index(sign.EXAMPLE_BEGIN) + len(sign.EXAMPLE_BEGIN) + 1, text.index(sign.EXAMPLE_END)
    map_hash = fnv1a32((REPO / "maps" / "5x5.map").read_bytes())
    assert text[start:end] == sign.worked_example(types, map_hash), \
        "lcmtypes/README.md's signing example is stale: paste `PYTHONPATH=host_tools python -m apq_tools.sign`"
    example = text[start:end]
    msg = sign.example_step(types, map_hash).encode()
    trailer_hex = example.split("trailer:\n")[-1].split("\n")[0].replace(" ", "")
    assert bytes.fromhex(trailer_hex) == sign.trailer(sign.EXAMPLE_KEY, 8, sign.EXAMPLE_COUNTER, "APQ_STEP", msg)

    snippet = text[text.index("```python", text.index("### Signing in a third-party robot")) + len("```python"):]
    snippet = snippet[:snippet.index("```")]
    scope: dict = {}
    exec(compile(snippet, "lcmtypes/README.md", "exec"), scope)
    signed = scope["apq_sign"](sign.EXAMPLE_KEY, 8, sign.EXAMPLE_COUNTER, "APQ_STEP", msg)
    assert signed == msg + bytes.fromhex(trailer_hex)
    assert scope["apq_open"](sign.EXAMPLE_KEY, "APQ_STEP", signed) == (msg, 8, sign.EXAMPLE_COUNTER)
    assert scope["apq_open"](bytes(32), "APQ_STEP", signed) is None  # another key
    assert scope["apq_open"](sign.EXAMPLE_KEY, "APQ_ACTION", signed) is None  # another channel
    assert scope["apq_open"](sign.EXAMPLE_KEY, "APQ_STEP", msg) is None  # unsigned
    assert list(types.step_t.decode(signed).pos) == [16, 18, 0, 0]  # LCM's decoder ignores the trailer
