"""The web decision maker: PBMORL's DecisionMaker protocol answered on the page.

:class:`WebDM` declares ``wants_context`` so PBMORL gives it the query's context
(:class:`pbmorl.core.decision.QueryContext`), and ``checkpointable = False``: a run with it keeps
no checkpoint, as the session's answer log is what resumes it. ``compare`` answers logged queries
from the session's log (catching up, nothing shown), and otherwise stores both policies (``.npz``,
the MOPPO snapshot format) and their rollout videos in ``queries/qNNN/``, shows the question and
blocks until the page answers; a closed session raises :class:`DecisionMakerStopped`. The final
context stores the preferred policies: the EP's ``top`` best by the model's predicted mean.
"""

from __future__ import annotations

import numpy as np

from pbmorl.core.decision import Answer, DecisionMakerStopped, QueryContext
from pbmorl.interactive.render import render_rollout
from pbmorl.interactive.server import SessionState
from pbmorl.interactive.session import Session

__all__ = ["WebDM", "LoggedDM"]


def _next_query(dm: LoggedDM | WebDM, F1: np.ndarray, F2: np.ndarray
                ) -> tuple[int, Answer | None]:
    """Number the next query of ``dm`` and return it with its logged answer (None if new)."""
    index = dm.n_queries
    dm.n_queries += 1
    logged = dm.session.logged(index, (F1, F2))
    return index, None if logged is None else Answer(logged)


class LoggedDM:
    """Any decision maker with the session's answer log in front: logged queries are answered
    from the log, new answers are appended (the console fallback uses it)."""

    def __init__(self, inner, session: Session) -> None:
        self.inner, self.session = inner, session
        self.n_queries = 0

    def compare(self, F1: np.ndarray, F2: np.ndarray) -> Answer:
        index, logged = _next_query(self, F1, F2)
        if logged is not None:
            return logged
        if isinstance(getattr(self.inner, "n_queries", None), int):
            self.inner.n_queries = index  # the console numbers the query as the run does
        answer = Answer(int(self.inner.compare(F1, F2)))
        self.session.append_answer(index, (F1, F2), int(answer))
        return answer


class WebDM:
    """Answers through :class:`SessionState` (see the module docstring).

    Args:
        session: the session directory. state: what the page shows.
        top: how many preferred policies the final page lists.
        video: keyword arguments of :func:`render_rollout` (width, height, max_frames), or
            None for no videos.
    """

    wants_context = True
    checkpointable = False  # the session's log replays a resumed run

    def __init__(self, session: Session, state: SessionState, top: int = 3,
                 video: dict | None = None) -> None:
        self.session, self.state, self.top = session, state, int(top)
        self.video = video
        self.n_queries = 0
        self._ctx: QueryContext | None = None

    # --- context ----------------------------------------------------------------------------
    def _ranked(self, ctx: QueryContext) -> list[dict]:
        if ctx.ep_mean is None:
            return []
        order = np.argsort(-ctx.ep_mean, kind="stable")
        return [{"F": ctx.ep[i].tolist(), "mean": float(ctx.ep_mean[i]),
                 "var": float(ctx.ep_var[i]) if ctx.ep_var is not None else 0.0}
                for i in order]

    def receive_context(self, ctx: QueryContext) -> None:
        self._ctx = ctx
        replaying = ctx.pair is not None and ctx.query_index < len(self.session.answers)
        fields = {"env_steps": int(ctx.env_steps), "ep": ctx.ep.tolist(),
                  "top": self._ranked(ctx)[:self.top], "queries_used": int(ctx.query_index)}
        if replaying:
            fields.update(phase="catching_up", catching_up=len(self.session.answers))
        elif ctx.pair is None:
            fields.update(phase="saving", message="saving the preferred policies")
        self.state.update(**fields)
        if ctx.pair is None:
            self._finish(ctx)

    def _side(self, rel_dir: str, name: str, F: np.ndarray, ctx: QueryContext) -> dict:
        out = {"F": np.asarray(F, dtype=float).tolist(), "policy": None, "video": None,
               "note": "no policy snapshot for this vector",
               "measures": ctx.measures.get(tuple(float(x) for x in np.asarray(F)))}
        snap = ctx.snapshot(F)
        if snap is None:
            return out
        self.session.save_npz(f"{rel_dir}/{name}.npz", snap)
        out.update(policy=f"{rel_dir}/{name}.npz", note="")
        if self.video is None:
            out["note"] = "videos are off (--no-video)"
            return out
        v = render_rollout(ctx.task_id, snap, self.session.path(rel_dir, f"{name}.gif"),
                           ctx.obs_clip, ctx.norm_eps, **self.video)
        out["video"] = f"{rel_dir}/{v['video']}" if v["video"] else None
        out["note"] = v["note"]
        return out

    def _finish(self, ctx: QueryContext) -> None:
        ranked = self._ranked(ctx) or [{"F": F.tolist(), "mean": float("nan"), "var": 0.0}
                                       for F in ctx.ep]
        final = []
        for k, entry in enumerate(ranked[:self.top]):
            side = self._side("final", f"p{k:02d}", np.array(entry["F"]), ctx)
            final.append({**side, "mean": entry["mean"]})
        self.session.write_json("final/final.json", final)
        self.state.update(final=final)

    # --- the protocol -----------------------------------------------------------------------
    def compare(self, F1: np.ndarray, F2: np.ndarray) -> Answer:
        index, logged = _next_query(self, F1, F2)
        if logged is not None:
            return logged
        ctx = self._ctx
        if ctx is None or ctx.pair is None or not (np.array_equal(ctx.pair[0], F1)
                                                   and np.array_equal(ctx.pair[1], F2)):
            raise RuntimeError("WebDM needs PBMORL's query context for every question")
        self.state.update(phase="preparing", message=f"rendering question {index + 1}")
        rel = f"queries/q{index:03d}"
        question = {"index": index, "left": self._side(rel, "left", F1, ctx),
                    "right": self._side(rel, "right", F2, ctx)}
        self.session.write_json(f"{rel}/query.json", question)
        self.state.ask(question)
        value = self.state.wait_answer(index)
        if value is None:
            raise DecisionMakerStopped("the session was closed on the page")
        return Answer(value)
