r"""``python -m pbmorl.interactive``: PBMORL with a person answering on a local web page.

    python -m pbmorl.interactive --task MO-Swimmer-v2 --budget 30000 --queries 4 \
        --config '{"iterations_per_round": 2, "moppo": {"num_steps": 128, "update_epochs": 2}}' \
        --video-frames 20 --session my-session

(a short session to try the page: 4 questions, one per round of 2 iterations on small rollouts,
about a minute; with the paper's settings, no ``--config``, 40 queries need ``--budget 4000000``
or more on Swimmer) checks its options (a budget PBMORL cannot spend, a malformed ``--config``:
one line, exit status 2, nothing written), prints the page's URL (127.0.0.1 only, with the session
token) and trains; at each consultation the page shows both candidates (rollout videos, objective
vectors, the EP with both highlighted), queries used out of the budget, env steps and the
preference model's top policies. Rerunning the same command (options may be omitted; a given
option must match the session) resumes at the same question by deterministic replay (see
:mod:`pbmorl.interactive.session`; replay costs the training time up to that question). When the
run ends the page lists the preferred policies with their videos and policy files; the server
keeps serving until "Close session" or Ctrl-C (``--exit-when-done`` exits at once). ``--console``
answers at the terminal instead (the console decision maker, with the same session log), for
machines without a browser. Without ``--session`` the session goes to
``$XDG_DATA_HOME/pbmorl-suite/sessions/default`` (``~/.local/share/...``), named on stdout.

One process per session: the command locks the session directory (:mod:`pbmorl.interactive.lock`)
before it writes anything or binds a port; a second command on the same ``--session`` exits
with status 3 and a message naming the holder's pid and host. The lock is released on exit,
Ctrl-C and SIGTERM (SIGTERM and SIGHUP are handled as Ctrl-C), and by the OS if the process dies.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import time
from collections.abc import Sequence

os.environ.setdefault("MUJOCO_GL", "egl")

__all__ = ["main", "objective_units", "axis_labels", "page_info", "finished_fields",
           "EXIT_BUSY"]

EXIT_BUSY = 3  # the session is in use by another process


def objective_units(task_id: str) -> list[str]:
    """Short unit labels of a task's objectives: episode returns of the per-step objectives of
    README's Environments table (speeds summed in m/s per control step)."""
    import envs

    return list(envs.task_spec(task_id).objective_units)


def axis_labels(names: list[str], units: list[str]) -> list[str]:
    """The page chart's axis titles: each objective's name with its unit, e.g. "speed (Σ m/s)"."""
    return [f"{n} {u}".strip() for n, u in zip(names, list(units) + [""] * len(names),
                                                  strict=False)]


def page_info(task_id: str, n_queries: int, budget: int, seed: int) -> dict:
    """The run's constants the page shows: objective names, units and the chart's axis titles."""
    import envs

    names = list(envs.task_spec(task_id).objective_names)
    units = objective_units(task_id)
    return {"task": task_id, "objectives": names, "units": units,
            "axes": axis_labels(names, units), "n_queries": int(n_queries),
            "budget": int(budget), "seed": int(seed)}


def finished_fields(session, result) -> dict:
    """The state the page shows when the run is over: no more questions, where the results are."""
    result_path, final_dir = session.path("result.json"), session.path("final")
    n, m = len(result.queries), len(result.ep_objectives)
    return {"phase": "finished", "queries_used": n, "env_steps": result.train_env_steps,
            "question": None,
            "message": f"done: {n} answers, {m} EP policies; result saved in {result_path}",
            "done": {"answers": n, "ep": m, "session": session.root, "result": result_path,
                     "final": final_dir + os.sep}}


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m pbmorl.interactive", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", help="task id (e.g. MO-Swimmer-v2, MMSD-v1)")
    p.add_argument("--budget", type=int,
                   help="training env steps of the run, all K policies together (the "
                        "equal-compute reading: Budget(B))")
    p.add_argument("--seed", type=int, help="run seed (new sessions: 0)")
    p.add_argument("--queries", type=int, help="queries q (new sessions: the config's, 40)")
    p.add_argument("--config", help="PBMORL config overrides as JSON, e.g. "
                   "'{\"moppo\": {\"num_envs\": 2}}'")
    p.add_argument("--session", default=None,
                   help="session directory (default: $XDG_DATA_HOME/pbmorl-suite/sessions/"
                        "default, i.e. ~/.local/share/...; named on stdout)")
    p.add_argument("--host", default="127.0.0.1", help="only 127.0.0.1 is accepted")
    p.add_argument("--port", type=int, default=0,
                   help="port (0: the session's previous one if free, else any free one)")
    p.add_argument("--top", type=int, default=3, help="preferred policies listed at the end")
    p.add_argument("--video-size", default="240x180", help="WIDTHxHEIGHT of rollout videos")
    p.add_argument("--video-frames", type=int, default=80, help="frames per video at most")
    p.add_argument("--no-video", action="store_true", help="show no rollout videos")
    p.add_argument("--console", action="store_true", help="answer at the terminal instead")
    p.add_argument("--exit-when-done", action="store_true", help="exit when the run ends")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt(signal.Signals(signum).name)


def _take(lock) -> None:
    """Take the session's lock (SessionBusyError when another process holds it)."""
    note = lock.acquire()
    if note:
        print(note, file=sys.stderr, flush=True)


def main(argv: list[str] | None = None) -> int:
    a = _parser().parse_args(argv)
    a.default_session = a.session is None
    if a.session is None:
        from pbmorl.interactive.options import default_session_dir
        a.session = default_session_dir()
    if a.host != "127.0.0.1":
        print(f"error: the server binds 127.0.0.1 only, not {a.host}", file=sys.stderr)
        return 2
    from pbmorl.interactive.lock import SessionBusyError, SessionLock

    handlers = {}  # SIGTERM/SIGHUP as Ctrl-C, so the cleanup (the lock) runs; an ignored
    if threading.current_thread() is threading.main_thread():  # one (nohup) stays ignored
        for sig in (signal.SIGTERM, signal.SIGHUP):
            if signal.getsignal(sig) is signal.SIG_DFL:
                handlers[sig] = signal.signal(sig, _interrupt)
    lock = SessionLock(a.session)
    try:
        if os.path.isdir(a.session):  # before the slow imports: a second process stops at once
            _take(lock)
        return _run(a, lock)
    except SessionBusyError as err:
        print(f"error: {err}", file=sys.stderr, flush=True)
        return EXIT_BUSY
    except KeyboardInterrupt:
        print("interrupted; rerun the same command to resume", flush=True)
        return 0
    finally:
        lock.release()
        for sig, handler in handlers.items():
            signal.signal(sig, handler)


def _checked_options(a: argparse.Namespace, config_class: type
                     ) -> tuple[dict | None, dict | None]:
    """The run's config overrides and video settings from the options, after every check a
    start can fail on (task, budget, config's fields and types, PBMORL's plan for the budget;
    a resumed session's stored arguments fill the ones left out).

    Raises:
        ValueError, TypeError, KeyError: one line naming the option (or field) and what it
            expects.
    """
    import envs
    from pbmorl.interactive.options import check_plan, parse_config, stored_args

    config = parse_config(a.config, config_class) if a.config else None
    if a.queries is not None:
        config = {**(config or {}), "n_queries": a.queries}
    try:
        w, h = (int(x) for x in a.video_size.lower().split("x"))
    except ValueError:
        raise ValueError(f"--video-size must be WIDTHxHEIGHT, e.g. 240x180, got "
                         f"{a.video_size!r}") from None
    video = None if a.no_video else {"width": w, "height": h, "max_frames": a.video_frames}
    if a.task is not None:
        envs.task_spec(a.task)
    if a.budget is not None and a.budget < 1:
        raise ValueError(f"--budget must be >= 1, got {a.budget}")
    if config is not None:
        config_class.coerce(config).validate()
    stored = stored_args(a.session)
    task = a.task if a.task is not None else stored.get("task")
    budget = a.budget if a.budget is not None else stored.get("budget")
    if task is not None and budget is not None:
        check_plan(task, int(budget), config if config is not None else stored.get("config"))
    return config, video


def _open_session(a: argparse.Namespace, lock, config):
    """The session folder ``a.session`` (made and locked when new); ``None`` after an error."""
    from pbmorl.interactive.session import Session, SessionMismatchError

    if not lock.held:  # a new session directory
        os.makedirs(a.session, exist_ok=True)
        _take(lock)
    try:
        exists = os.path.exists(os.path.join(a.session, "run.json"))
        session = Session(a.session, {
            "task": a.task, "budget": a.budget,
            "seed": a.seed if a.seed is not None or exists else 0,
            "config": config if config is not None or exists else {}})
    except SessionMismatchError as err:
        print(f"error: {err}", file=sys.stderr)
        return None
    note = (f"resuming session {session.root}: {len(session.answers)} recorded answers"
            if session.resumed else f"new session {session.root}")
    if a.default_session:
        note += " (the default folder; --session DIR picks another)"
    print(note, flush=True)
    return session


def _run_console(run, session, objective_names: Sequence[str]) -> int:
    """The run with questions asked at the terminal; the exit status."""
    from pbmorl.core.decision import ConsoleDM
    from pbmorl.core.interface import RunStoppedError
    from pbmorl.interactive.dm import LoggedDM

    result_path = session.path("result.json")
    try:
        result = run(LoggedDM(ConsoleDM(objective_names), session))
    except RunStoppedError as err:
        print(f"{err}; rerun to resume", file=sys.stderr)
        return 0
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    result.save(result_path)
    print(f"done: {len(result.ep_objectives)} EP policies; result in {result_path}")
    return 0


def _run_web(a: argparse.Namespace, run, session, info: dict, video) -> int:
    """The run with questions asked on the browser page (served until stopped); the status."""
    from pbmorl.core.interface import RunResult, RunStoppedError
    from pbmorl.interactive.dm import WebDM
    from pbmorl.interactive.server import SessionState, start_server

    result_path = session.path("result.json")
    state = SessionState(session, info)
    port = a.port
    if not port and os.path.exists(session.path("server.json")):
        port = int(session.read_json("server.json").get("port", 0))
    try:
        server, url = start_server(state, port=port, token=session.token())
    except OSError:  # the previous port is taken: any free one
        if a.port:
            raise
        server, url = start_server(state, port=0, token=session.token())
    session.write_json("server.json", {"url": url, "port": server.server_address[1],
                                       "pid": os.getpid()}, mode=0o600)
    print(f"open {url}", flush=True)
    status = 0
    try:
        if os.path.exists(result_path) and os.path.exists(session.path("final", "final.json")):
            result = RunResult.load(result_path)
            state.update(final=session.read_json("final/final.json"))
        else:
            state.update(phase="catching_up" if session.answers else "training",
                         catching_up=len(session.answers))
            result = run(WebDM(session, state, top=a.top, video=video))
            result.save(result_path)
        state.update(**finished_fields(session, result))
        print(f"done: result in {result_path}", flush=True)
        if not a.exit_when_done:
            while not state.stopped:
                time.sleep(0.2)
    except RunStoppedError as err:
        print(f"{err}; rerun the same command to resume", flush=True)
    except KeyboardInterrupt:
        print("interrupted; rerun the same command to resume", flush=True)
    except ValueError as err:  # a session's log that disagrees with the replay, a too small budget
        print(f"error: {err}", file=sys.stderr)
        status = 2
    finally:
        state.stop()
        server.shutdown()
        server.server_close()
    return status


def _run(a: argparse.Namespace, lock) -> int:
    from pbmorl.algorithm import PBMORL
    from pbmorl.core.interface import Budget, RunResult

    try:  # check the options before a session is touched or a URL printed
        config, video = _checked_options(a, PBMORL.config_class)
    except (ValueError, TypeError, KeyError) as err:
        text = err.args[0] if isinstance(err, KeyError) and err.args else err
        print(f"error: {text}", file=sys.stderr)
        return 2
    import envs
    session = _open_session(a, lock, config)
    if session is None:
        return 2
    args = session.args
    spec = envs.task_spec(args["task"])

    def run(dm) -> RunResult:
        return PBMORL().run(args["task"], Budget(int(args["budget"])), int(args["seed"]),
                            decision_maker=dm, config=args["config"], progress=not a.quiet)

    if a.console:
        return _run_console(run, session, spec.objective_names)
    n_queries = PBMORL.config_class.coerce(args["config"]).n_queries
    info = page_info(args["task"], n_queries, int(args["budget"]), int(args["seed"]))
    return _run_web(a, run, session, info, video)
