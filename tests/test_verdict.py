"""The README's verdict is what the committed CSVs say, and renders claims as they are."""

from __future__ import annotations

import os

import pandas as pd
import pytest

from reproduce.report import verdict

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_committed_readme_matches_the_committed_csvs():
    with open(os.path.join(ROOT, "README.md")) as fh:
        readme = fh.read()
    assert verdict.render(readme, os.path.join(ROOT, "results")) == readme, (
        "README.md's verdict differs from results/: run python -m reproduce.verdict")


def _write_go2(folder, claims, seeds):
    os.makedirs(folder, exist_ok=True)
    pd.DataFrame(seeds).to_csv(os.path.join(folder, "table1_seeds.csv"), index=False)
    pd.DataFrame([{"setting": "PBMORL", "metric": "avg_speed_mps", "paper": 5.5442},
                  {"setting": "PBMORL", "metric": "avg_torque_nm", "paper": 28.4631}]).to_csv(
        os.path.join(folder, "table1.csv"), index=False)
    if claims is not None:
        pd.DataFrame(claims).to_csv(os.path.join(folder, "table1_claims.csv"), index=False)


def _seed(pref, setting, speed, survived=1.0):
    return {"preference": pref, "setting": setting, "seed": 0, "avg_speed_mps": speed,
            "survived": survived}


def test_go2_block_marks_each_claim_and_prefers_the_whole_table(tmp_path):
    results = tmp_path / "results"
    readme = ("# x\n<!-- verdict:replication -->\n<!-- /verdict:replication -->\n"
              "<!-- verdict:go2 -->\nold text\n<!-- /verdict:go2 -->\ntail\n"
              "<!-- verdict:paper_row -->\n<!-- /verdict:paper_row -->\n")
    # nothing run yet
    assert "no finished run yet" in verdict.render(readme, str(results))
    seeds = [_seed("High speed", "PBMORL", 3.2, 0.8),
             _seed(None, "Scalarized PPO basic reward [0.9, 0.1]", 2.0),  # written as ""
             _seed(None, "Scalarized PPO basic reward [0.1, 0.9]", 0.0)]
    _write_go2(results / "go2-4m" / "partial", None, seeds)  # no claim checkable: no CSV
    text = verdict.render(readme, str(results))
    assert "3 of its 13 rows so far (partial)" in text and "no claim of the paper" in text
    assert "fastest 3.200 m/s (paper: 5.5442)" in text and "survived share" in text
    assert "old text" not in text and "<!-- /verdict:go2 -->\ntail\n" in text
    claims = [{"claim": "A", "ours": "1 of 2", "paper": "9 of 10", "holds": "no"},
              {"claim": "B", "ours": "0.1 m/s away", "paper": "0.10 m/s away", "holds": "yes"}]
    _write_go2(results / "go2-4m", claims, seeds)  # the whole table wins over the partial one
    text = verdict.render(readme, str(results))
    assert "all 13 rows" in text and "partial" not in text
    assert "- A: **does not hold** (ours 1 of 2; paper 9 of 10)." in text
    assert "- B: **holds** (ours 0.1 m/s away; paper 0.10 m/s away)." in text
    assert verdict.render(text, str(results)) == text  # idempotent


def _sign(task, peer, ours, paper, p):
    return {"task": task, "preferred_objective": "f1", "metric": "eps_star",
            "reference": "PBMORL", "peer": peer, "ours_advantage": 0.0, "paper_advantage": 0.0,
            "ours_outcome": ours, "paper_outcome": paper, "agrees_with_paper": ours == paper,
            "p_value": p, "seeds_reference": 5, "seeds_peer": 5}


def test_replication_block_counts_each_peer_and_names_what_is_missing(tmp_path):
    results = tmp_path / "results"
    lines = verdict.replication_block(str(results))
    assert len(lines) == 1 and lines[0].count("python -m reproduce.table") == 4
    (results / "small").mkdir(parents=True)
    pd.DataFrame([_sign("MO-Ant-v2", "MOMPO", "win", "win", 0.008),
                  _sign("MO-Hopper-v2", "MOMPO", "loss", "win", 0.2),
                  _sign("MO-Swimmer-v2", "MOMPO", "level", "level", 1.0),
                  _sign("MO-Ant-v2", "MORAL", "loss", "win", 0.03)]).to_csv(
        results / "small" / "table6_signs.csv", index=False)
    text = "\n".join(verdict.replication_block(str(results)))
    assert "[Table 6](results/small/table6.md)" in text and "at least 5 seed(s)" in text
    # counted by hand from the four rows above
    assert ("vs MOMPO, ε*: PBMORL wins 1, loses 1, level 1 of 3 rows (the paper: wins 2, "
            "loses 0, level 1 of 3); the outcome agrees with the paper's in 2 of 3 rows; "
            "p < 0.05 in 1 of the win/loss rows") in text
    assert "vs MORAL, ε*: PBMORL wins 0, loses 1, level 0 of 1 rows" in text
    assert "p < 0.05 in 1 of the win/loss rows" in text.split("vs MORAL")[1]
    assert text.count("python -m reproduce.table") == 3  # table6 at small is no longer missing


def test_missing_markers_and_check_mode(tmp_path, capsys):
    with pytest.raises(ValueError, match="verdict:replication"):
        verdict.render("# no markers\n", str(tmp_path))
    readme = tmp_path / "README.md"
    readme.write_text("<!-- verdict:replication -->\n<!-- /verdict:replication -->\n"
                      "<!-- verdict:go2 -->\nstale\n<!-- /verdict:go2 -->\n"
                      "<!-- verdict:paper_row -->\n<!-- /verdict:paper_row -->\n")
    args = ["--readme", str(readme), "--results", str(tmp_path / "results")]
    assert verdict.main([*args, "--check"]) == 1 and "stale" in readme.read_text()
    assert verdict.main(args) == 0 and "stale" not in readme.read_text()
    assert verdict.main([*args, "--check"]) == 0
    readme.write_text("nothing\n")
    assert verdict.main(args) == 2 and "no '<!-- verdict:" in capsys.readouterr().err


def test_a_partial_grid_gets_a_progress_line_from_its_progress_file(tmp_path):
    results = tmp_path / "results"
    part = results / "small" / "partial"
    part.mkdir(parents=True)
    pd.DataFrame([{"table": "table6", "budget": "small", "protocol": "paper", "seeds": "0-2",
                   "selection": "3 of the budget's 5 seeds", "runs_done": 12,
                   "runs_total": 270}]).to_csv(part / "table6_progress.csv", index=False)
    lines = verdict.replication_block(str(results))
    assert lines[-1] == ("- Progress: [Table 6 at `small`](results/small/partial/table6.md), "
                         "protocol paper: 12 of 270 runs of seeds 0-2 finished, 3 of the "
                         "budget's 5 seeds.")
    assert sum(ln.startswith("- Progress") for ln in lines) == 1  # table 7 has no partial grid


def _row_csv(path, cells):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    pd.DataFrame([{"task": "MO-Hopper-v2", "preferred_objective": "f2", "algorithm": a,
                   "metric": "eps_star", "mean": m, "std": None, "seeds": n, "paper_mean": p,
                   "paper_std": 0.1} for a, m, n, p in cells]).to_csv(path, index=False)


def test_paper_row_block_compares_each_column_and_ranks_pbmorl(tmp_path):
    results = str(tmp_path / "results")
    assert "no column finished yet" in verdict.paper_row_block(results)[0]
    _row_csv(os.path.join(results, "paper-hopper", "partial", "table6.csv"),
             [("MORL-Adaptation", 9.977, 1, 9.942), ("MOMPO", 8.0, 1, 8.583)])
    lines = verdict.paper_row_block(results)
    assert ("2 of its 7 columns so far: [Table 6](results/paper-hopper/partial/table6.md))"
            in lines[0])
    # 9.977 − 9.942 = +0.035, 9.977 / 9.942 = 1.0035; 8 − 8.583 = −0.583, 8 / 8.583 = 0.932
    assert "- MORL-Adaptation: ours 9.977 (1 seed), paper 9.942: difference +0.035, " \
           "ratio 1.004." in lines
    assert "- MOMPO: ours 8.000 (1 seed), paper 8.583: difference -0.583, ratio 0.932." in lines
    assert lines[-1].startswith("- PBMORL's rank: not known yet")
    # Table 7's columns join; PBMORL 2nd of 3 here (RA better), 1st of 3 in the paper
    _row_csv(os.path.join(results, "paper-hopper", "partial", "table7.csv"),
             [("PBMORL", 5.0, 3, 4.587), ("RA", 4.9, 3, 4.903)])
    lines = verdict.paper_row_block(results)
    assert lines[0].endswith("4 of its 7 columns so far: [Table 6](results/paper-hopper/partial/"
                             "table6.md), [Table 7](results/paper-hopper/partial/table7.md)):")
    assert lines[-1] == "- PBMORL ranks 2 of the 4 columns: not the paper's (1 of 4)."
    # the whole table wins over its partial copy
    _row_csv(os.path.join(results, "paper-hopper", "table7.csv"),
             [("PBMORL", 4.0, 3, 4.587), ("RA", 4.9, 3, 4.903)])
    lines = verdict.paper_row_block(results)
    assert lines[-1] == "- PBMORL ranks 1 of the 4 columns: the paper's."
    assert "[Table 7](results/paper-hopper/table7.md)" in lines[0]


def _partial_grid(results, done, total, signs):
    part = results / "small" / "partial"
    part.mkdir(parents=True, exist_ok=True)
    pd.DataFrame([{"table": "table6", "budget": "small", "protocol": "paper", "seeds": "0-2",
                   "selection": "3 of the budget's 5 seeds", "runs_done": done,
                   "runs_total": total}]).to_csv(part / "table6_progress.csv", index=False)
    pd.DataFrame(signs).to_csv(part / "table6_signs.csv", index=False)


def test_an_unfinished_partial_grid_shows_its_sign_counts_as_interim_only(tmp_path):
    results = tmp_path / "results"
    one = dict(_sign("MO-Ant-v2", "MOMPO", "win", "win", None), seeds_peer=1, seeds_reference=3)
    _partial_grid(results, 12, 270, [one, dict(_sign("MMSD-v1", "MOMPO", "loss", "win", 0.2),
                                               seeds_reference=2, seeds_peer=3)])
    lines = verdict.replication_block(str(results))
    at = next(i for i, ln in enumerate(lines) if ln.startswith("- Progress"))
    assert lines[at + 1] == ("  - So far, not yet a verdict: the 2 (row, peer) pairs with "
                             "finished runs on both sides (1–3 seed(s) a side):")
    assert lines[at + 2].startswith("    - vs MOMPO, ε*: PBMORL wins 1, loses 1, level 0 of 2")
    assert not any(ln.startswith("**[Table 6]") for ln in lines)


def test_a_finished_partial_grid_gets_its_verdict_labelled_with_its_seeds(tmp_path):
    results = tmp_path / "results"
    signs = [dict(_sign("MO-Ant-v2", "MOMPO", "win", "win", 0.1), seeds_reference=3,
                  seeds_peer=3), dict(_sign("MO-Ant-v2", "MORAL", "level", "win", 1.0),
                                      seeds_reference=3, seeds_peer=3)]
    _partial_grid(results, 270, 270, signs)
    text = "\n".join(verdict.replication_block(str(results)))
    assert ("**[Table 6](results/small/partial/table6.md), `small` budget, protocol paper"
            in text)
    assert "(seeds 0-2 of every cell, 3 of the budget's 5 seeds: all 270 runs;" in text
    assert "vs MORAL, ε*: PBMORL wins 0, loses 0, level 1 of 1 rows" in text
    assert "Progress" not in text and "So far" not in text
    # the budget's 5 seeds are still to run: table6 stays among the commands not run
    assert "`python -m reproduce.table6 --budget small`" in text
