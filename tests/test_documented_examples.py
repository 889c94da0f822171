"""Every documented example runs as written (issue 35, item 1).

Runs each fenced ``python`` and ``bash`` block of README.md and docs/guide.md, and every command
shown as a command line (an indented ``python -m ...`` line) in a module's ``--help`` text, so an
example that fails is a failing test. Blocks fenced as ``text`` (synopses with ``[options]``) and
help lines with placeholders (``RUN.json``, ``[--seeds K]``, ``A|B``) are synopses, not commands.
The only commands not run are listed in :data:`NOT_RUN`, each with its reason; a documented
command that is neither run nor listed fails :func:`test_every_documented_command_is_covered`.

The browser decision maker's command is run as a person would use it: the test waits for the
page, answers each question over HTTP by a simulated person's utility (the page's own requests,
:mod:`pbmorl.interactive.scripted`), and closes the session when the run is over.
"""

from __future__ import annotations

import ast
import glob
import json
import os
import re
import shlex
import subprocess
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DOCS = ("README.md", os.path.join("docs", "guide.md"))
TIMEOUT_S = 600  # per example; each takes well under a minute of CPU

NOT_RUN = {
    "bash scripts/main.sh": "the main job itself: CI runs it (scripts/test.sh's last step, from "
                            "fresh records into local/, outputs checked); 4 to 8 min here",
    "bash scripts/test.sh": "CI itself (.ci/run calls it): ruff, this whole test suite (this file "
                            "included) and then the main job",
}


def fenced_blocks(path: str) -> list[tuple[str, int, str]]:
    """The fenced code blocks of a Markdown file: (language, first line number, text)."""
    out, lang, start, body = [], None, 0, []
    with open(os.path.join(ROOT, path), encoding="utf-8") as fh:
        for n, line in enumerate(fh, 1):
            fence = re.match(r"^```(\w*)\s*$", line)
            if fence and lang is None:
                lang, start, body = fence.group(1), n + 1, []
            elif line.startswith("```") and lang is not None:
                out.append((lang, start, "".join(body)))
                lang = None
            elif lang is not None:
                body.append(line)
    return out


def command_lines(text: str) -> list[str]:
    """The commands of a shell block: ``\\`` continuations joined, comments dropped, each
    re-quoted from its tokens."""
    joined = re.sub(r"\\\n\s*", " ", text)
    return [shlex.join(tokens) for line in joined.splitlines()
            if (tokens := shlex.split(line, comments=True))]


def _placeholder(token: str) -> bool:
    return bool(re.search(r"[\[\]|…]|\.\.\.", token)
                or re.fullmatch(r"[A-Z][A-Z_]*(\.[a-z]+)?", token))


def help_commands() -> list[tuple[str, str]]:
    """(module, command) of each indented ``python -m`` line of a module docstring (the
    ``--help`` text of modules whose description is their docstring) that has no
    placeholder."""
    found = []
    for path in sorted(glob.glob(os.path.join(ROOT, "reproduce", "**", "*.py"), recursive=True)
                       + glob.glob(os.path.join(ROOT, "pbmorl", "**", "*.py"), recursive=True)):
        with open(path, encoding="utf-8") as fh:
            doc = ast.get_docstring(ast.parse(fh.read()), clean=False) or ""
        doc = re.sub(r"\\\n\s*", " ", doc)  # continuation lines joined
        for match in re.finditer(r"^ {4,}(python -m [^\n]*)", doc, re.M):
            command = command_lines(match.group(1))[0]
            if not any(_placeholder(t) for t in shlex.split(command)):
                found.append((shlex.split(command)[2], command))
    return found


def doc_cases() -> list[tuple[str, str, str]]:
    """(case id, language, code) of every python block and every command of a bash block."""
    cases = []
    for doc in DOCS:
        for lang, line, text in fenced_blocks(doc):
            if lang == "python":
                cases.append((f"{doc}:{line}", "python", text))
            elif lang == "bash":
                cases += [(f"{doc}:{line}", "bash", c) for c in command_lines(text)]
    return cases


def _env() -> dict[str, str]:
    bin_dir = os.path.dirname(sys.executable)  # `python` is the suite's interpreter
    return {**os.environ, "PATH": bin_dir + os.pathsep + os.environ.get("PATH", ""),
            "OMP_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1"}


def _run_python(code: str, cwd: str) -> None:
    script = os.path.join(cwd, "example.py")
    with open(script, "w", encoding="utf-8") as fh:
        fh.write(code)
    proc = subprocess.run([sys.executable, script], cwd=cwd, env=_env(), capture_output=True,
                          text=True, timeout=TIMEOUT_S)
    assert proc.returncode == 0, proc.stderr[-3000:]
    from pbmorl.core.interface import RunResult

    for saved in re.findall(r"\.save\(\"([^\"]+)\"\)", code):  # what it says it writes
        run = RunResult.load(os.path.join(cwd, saved))
        assert len(run.queries) >= 1 and len(run.ep_objectives) >= 1


def _run_interactive(command: str, cwd: str) -> None:
    """The browser command with a simulated person answering on the page until the run ends."""
    from pbmorl.core.decision import SimulatedDM, prefers_objective
    from pbmorl.interactive.scripted import get_state, post, server_url, wait_for

    tokens = shlex.split(command)
    session = os.path.join(cwd, tokens[tokens.index("--session") + 1])
    proc = subprocess.Popen(["bash", "-c", command], cwd=cwd, env=_env(), text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    person, answered = SimulatedDM(prefers_objective(0)), 0
    try:
        url = server_url(session, timeout=TIMEOUT_S)
        while True:
            state = wait_for(url, lambda s: s["phase"] in ("question", "finished"),
                             timeout=TIMEOUT_S, proc=proc)
            if state["phase"] == "finished":
                break
            q = state["question"]
            value = int(person.compare(np.array(q["left"]["F"]), np.array(q["right"]["F"])))
            name = {1: "left", -1: "right", 0: "indifferent"}[value]
            assert post(url, "/api/answer", {"query": q["index"], "answer": name})[0] == 200
            answered += 1
            wait_for(url, lambda s, i=q["index"]: (s["question"] or {}).get("index") != i,
                     timeout=TIMEOUT_S, proc=proc)
        assert get_state(url)["queries_used"] == answered >= 1
        post(url, "/api/stop", b"")  # the page's "Close session"
        out, _ = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, out[-3000:]
    with open(os.path.join(session, "result.json"), encoding="utf-8") as fh:
        assert len(json.load(fh)["queries"]) == answered


def _run_command(command: str, cwd: str) -> None:
    if command.startswith("python -m pbmorl.interactive"):
        return _run_interactive(command, cwd)
    proc = subprocess.run(["bash", "-c", command], cwd=ROOT, env=_env(), capture_output=True,
                          text=True, timeout=TIMEOUT_S)
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-3000:]


@pytest.mark.parametrize("case, lang, code", doc_cases(), ids=[c[0] for c in doc_cases()])
def test_documented_example_runs(tmp_path, case, lang, code):
    if lang == "bash" and code in NOT_RUN:
        pytest.skip(f"not run: {NOT_RUN[code]}")
    if lang == "python":
        _run_python(code, str(tmp_path))
    else:
        _run_command(code, str(tmp_path))


@pytest.mark.parametrize("module, command", help_commands(),
                         ids=[m for m, _ in help_commands()])
def test_help_command_runs(tmp_path, module, command):
    shown = subprocess.run([sys.executable, "-m", module, "--help"], cwd=ROOT, env=_env(),
                           capture_output=True, text=True, timeout=120)
    assert shown.returncode == 0
    assert " ".join(shlex.split(command)[:4]) in " ".join(shown.stdout.split())  # shown there
    doc_commands = {c for _, lang, c in doc_cases() if lang == "bash"}
    if command in doc_commands:
        pytest.skip("the same command as a documented example, run there")
    _run_command(command, str(tmp_path))


def test_every_documented_command_is_covered():
    """The examples exist (the scan finds them), and every command the tests skip is listed with
    its reason: nothing is skipped silently."""
    cases = doc_cases()
    assert sum(lang == "python" for _, lang, _ in cases) >= 2
    bash = [c for _, lang, c in cases if lang == "bash"]
    assert any(c.startswith("python -m pbmorl.interactive") for c in bash)
    assert set(NOT_RUN) <= set(bash)  # a listed reason for a command the docs no longer show
    assert {m for m, _ in help_commands()} >= {"pbmorl.interactive",
                                               "reproduce.check_outputs"}


def test_the_docs_agree_with_what_plan_measured():
    """The main job's and the budgets' wording of the small Table 6 agree with ``--plan``'s
    figure (33–48 h on 2 workers for its 450 runs), and the docs say what the speed check
    measured: pinned to one core, idle and loaded (issue 35, item 7)."""
    import reproduce.grid.budgets as budgets

    texts = {path: open(os.path.join(ROOT, path), encoding="utf-8").read()
             for path in ("scripts/main.sh", "reproduce/grid/budgets.py", "docs/guide.md",
                          "README.md")}
    for path, text in texts.items():
        assert not re.search(r"about a day|in a day", text), f"{path} still says a day"
    for path in ("scripts/main.sh", "reproduce/grid/budgets.py", "docs/guide.md"):
        assert re.search(r"33.48 h on 2 workers, 67.95 core-hours", texts[path]), path
        assert "1.5 to" in texts[path] and "450 runs" in texts[path], path
    assert "1.5 to 2 days" in budgets.get_budget("small").description
    for path in ("README.md", "docs/guide.md"):
        plan = texts[path]
        assert "pinned to one core" in plan and "43 s" in plan and "92 s" in plan, path
