"""`agplan reproduce`: the job list, the statistics, the final swarm's terms, local and
Dask executors giving the same numbers, resuming, bad input and Ctrl-C, and a --quick
report with its tables and figures."""
import csv
import json
import os
import re
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import agplan
from agplan.cli import main
from agplan.reproduce import SELECTIONS, Budget, Job, jobs_for, parse_seeds
from agplan.reproduce.execute import pending, run_dask, run_local
from agplan.reproduce.summary import load_rows
from agplan.reproduce.stats import describe, pareto_mask

TINY = Budget(particles=12, iterations=4, ipopt_max_iter=3, rrt_samples=500)


def test_jobs_are_unique_stable_and_named_from_their_configuration():
    jobs = jobs_for(SELECTIONS, [1, 2], Budget())
    names = [j.name for j in jobs]
    assert len(names) == len(set(names))
    assert names == [j.name for j in jobs_for(SELECTIONS, [1, 2], Budget())]
    # Another budget, group, seed or smoothing is another folder.
    j = jobs[0]
    for other in (replace(j, particles=7), replace(j, group=2), replace(j, seed=9),
                  replace(j, smooth=False), replace(j, encoding="controls")):
        assert other.name != j.name
    # Every part brings Experiment 1's AIWPSO runs it is compared with.
    for part in ("exp5", "exp6", "exp7", "rrtstar", "sensitivity", "pareto"):
        js = jobs_for([part], [1], Budget())
        assert any(x.experiment == 1 and x.planner == "aiwpso" and x.swarm_terms for x in js), part
    sens = jobs_for(["sensitivity"], [1], Budget())
    assert {x.group for x in sens} == set(range(1, 8))
    with pytest.raises(ValueError, match="--only must be one of exp1, .*, got 'bogus'"):
        jobs_for(["bogus"], [1], Budget())


def test_parse_seeds_and_describe():
    assert parse_seeds("1-3,7") == [1, 2, 3, 7]
    for bad in ("", "a", "3-1", "1,,2"):
        with pytest.raises(ValueError, match="--seeds"):
            parse_seeds(bad)
    assert describe([3.0, None, float("nan"), 1.0, 2.0]) == {"median": 2.0, "min": 1.0,
                                                            "max": 3.0, "n": 3}
    assert describe([None]) is None


def test_pareto_mask_matches_brute_force(rng):
    for n in (1, 2, 7, 60):
        for _ in range(20):
            p = rng.integers(0, 6, size=(n, 2)).astype(float)   # many ties
            mask = pareto_mask(p)
            for i in range(n):
                dominated = any(np.all(p[j] <= p[i]) and np.any(p[j] < p[i]) for j in range(n))
                assert mask[i] == (not dominated), (p, i)


@pytest.mark.slow
def test_swarm_terms_are_every_particles_terms_and_change_nothing(world):
    sc = agplan.experiment(1)
    kw = dict(particles=10, iterations=3, seed=4, progress=False, smooth=False)
    for enc in ("tracker", "controls"):
        a = agplan.plan(sc, world, options={"encoding": enc}, **kw)
        b = agplan.plan(sc, world, options={"encoding": enc, "swarm_terms": True}, **kw)
        assert "swarm_terms" not in a.extra
        st = b.extra["swarm_terms"]
        assert set(st) == set(agplan._core.TERM_KEYS)
        assert all(len(v) == 10 for v in st.values())
        assert a.objective == b.objective and np.array_equal(a.history, b.history)
        five = sum(np.asarray(st[k]) for k in ("F_UAV_H", "F_UAV_E", "F_UAV_D", "F_UGV_E", "F_UGV_D"))
        np.testing.assert_allclose(st["F_plain_sum"], five, rtol=1e-12)
        w = sc.weights.as_tuple()
        weighted = sum(wi * np.asarray(st[k]) for wi, k in
                       zip(w, ("F_UAV_H", "F_UAV_E", "F_UAV_D", "F_UGV_E", "F_UGV_D")))
        pen = sum(np.asarray(st[k]) for k in ("punish_uav", "punish_ugv", "punish_constraints"))
        np.testing.assert_allclose(st["F"], weighted + pen, rtol=1e-9)
        # With 10 particles every personal best is a candidate of the exact ranking (16),
        # so none of them beats the plan returned.
        assert min(st["F"]) >= b.objective["F"] * (1 - 1e-9)
    with pytest.raises(ValueError, match="swarm_terms"):
        agplan.plan(sc, world, options={"swarm_terms": 1}, **kw)


def _fingerprint(runs: Path, jobs):
    out = {}
    for r in load_rows(runs, jobs):
        out[r["job"]] = (r["F"], r["feasible"], tuple(r["history"]),
                         tuple(r["swarm_terms"]["F"]) if r["swarm_terms"] else None)
    return out


@pytest.mark.slow
def test_dask_cluster_gives_the_local_executors_numbers(tmp_path):
    distributed = pytest.importorskip("distributed")
    jobs = [Job(1, "aiwpso", s, enc, "guided", 4, TINY.particles, TINY.iterations,
                swarm_terms=True, smooth=False) for s in (1, 2) for enc in ("tracker", "controls")]
    run_local(jobs, tmp_path / "local", workers=2, stop_requested=lambda: False)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        run_dask(jobs, tmp_path / "dask", client, stop_requested=lambda: False)
    a, b = _fingerprint(tmp_path / "local", jobs), _fingerprint(tmp_path / "dask", jobs)
    assert len(a) == len(jobs) and a == b
    assert not pending(jobs, tmp_path / "dask")


@pytest.mark.parametrize("argv, flag", [
    (["--only", "exp1,bogus"], "--only"),
    (["--seeds", "0"], "--seeds"),
    (["--seeds", "two"], "--seeds"),
    (["--workers", "0"], "--workers"),
])
def test_bad_input_names_the_flag_and_value(tmp_path, capsys, argv, flag):
    assert main(["reproduce", "--out", str(tmp_path / "r"), *argv]) == 2
    err = capsys.readouterr().err
    assert flag in err and argv[1].split(",")[-1] in err
    assert not (tmp_path / "r" / "runs").exists()


def test_bad_out_is_refused(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["reproduce", "--out", str(f), "--quick"]) == 2
    assert "--out" in capsys.readouterr().err
    d = tmp_path / "someone_else"
    d.mkdir()
    (d / "notes.txt").write_text("mine")
    assert main(["reproduce", "--out", str(d), "--quick"]) == 2
    assert "--out" in capsys.readouterr().err and (d / "notes.txt").read_text() == "mine"


@pytest.mark.slow
def test_ctrl_c_stops_promptly_and_a_rerun_resumes(tmp_path):
    out = tmp_path / "r"
    cmd = [sys.executable, "-m", "agplan.cli", "reproduce", "--out", str(out), "--quick",
           "--seeds", "1", "--only", "exp1", "--workers", "2", "--no-figures"]
    lines = []
    with subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True) as proc:
        t_end = time.time() + 120
        for line in proc.stderr:
            lines.append(line)
            if "[1/4]" in line or time.time() > t_end:
                break
        assert any("[1/4]" in x for x in lines), "".join(lines)
        t0 = time.perf_counter()
        proc.send_signal(signal.SIGINT)
        rest = proc.stderr.read()
        rc = proc.wait(timeout=30)
        stopped_in = time.perf_counter() - t0
    assert rc == 130, "".join(lines) + rest
    assert "resumes" in rest
    # Within a second or two on a quiet machine; the load of a shared one stretches it.
    assert stopped_in < 3.0 * max(1.0, os.getloadavg()[0] / (os.cpu_count() or 1)), stopped_in
    done = sorted(p.name for p in (out / "runs").iterdir())
    assert done and all(not n.startswith(".") for n in done), done
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    m = re.search(r"4 jobs, (\d+) already done, (\d+) to run", r.stderr)
    assert m and int(m.group(1)) >= len(done) and int(m.group(1)) + int(m.group(2)) == 4, r.stderr


@pytest.mark.slow
def test_quick_report_has_every_table_and_figure(tmp_path):
    out = tmp_path / "rep"
    t0 = time.perf_counter()
    rc = main(["reproduce", "--out", str(out), "--quick", "--seeds", "1",
               "--only", "exp5,pareto", "--workers", "2"])
    assert rc == 0
    first = time.perf_counter() - t0
    # Every job folder is a whole result folder, its vehicles/ included.
    assert all((d / "vehicles" / "ugv.csv").is_file() for d in (out / "runs").iterdir())
    report = (out / "report.md").read_text()
    for table in ("summary", "planners", "table6", "exp5", "pareto"):
        assert (out / f"{table}.csv").is_file(), table
        assert f"({table}.csv)" in report, table
        with open(out / f"{table}.csv") as fh:
            assert len(list(csv.reader(fh))) >= 2, table   # a header and rows
    figs = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", report)
    for name in ("fig5_8_exp1_topview", "fig5_8_exp1_speed", "fig9_pareto", "fig11_pso_topview",
                 "sec53_convergence"):
        assert any(name in f for f in figs), name
    for f in figs:
        p = out / f
        assert p.is_file() and p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", f
    assert "docs/model.md" in report and "§9" in report
    # One verdict per claim, and the side-by-side variants.
    with open(out / "summary.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert rows and all(r["verdict"] for r in rows)
    assert any(r["ours_paper_setup"] for r in rows)
    # A rerun plans nothing and rebuilds the same tables.
    before = (out / "summary.csv").read_text()
    t0 = time.perf_counter()
    assert main(["reproduce", "--out", str(out), "--quick", "--seeds", "1",
                 "--only", "exp5,pareto", "--no-figures"]) == 0
    assert (out / "summary.csv").read_text() == before
    assert time.perf_counter() - t0 < first


# ---------------------------------------------------------------- verdicts on made-up rows

def _row(planner="aiwpso", variant=("tracker", "guided"), seed=1, group=4, smooth=True,
         experiment=1, **values):
    from agplan.reproduce.summary import METRICS, TERMS
    row = {"job": f"{planner}-{variant}-{group}-{seed}-{smooth}", "dir": "", "experiment": experiment,
           "planner": planner, "encoding": variant[0] if variant else "-",
           "init": variant[1] if variant else "-", "group": group, "seed": seed, "smooth": smooth,
           "status": "ok", "feasible": True, "smoothing": "smoothed", "smoothing_method": None,
           "runtime_s": 1.0,
           "optimize_s": 1.0, "history": [], "swarm_terms": None, "raw_F": None}
    for k in TERMS + ("F_no_terminal",):
        row[k] = 1000.0
    for k in METRICS:
        row[k] = row["raw_" + k] = 0.0
    row.update(values)
    return row


def _verdicts(tmp_path, rows, selection, seeds=(1, 2, 3)):
    from agplan.reproduce.summary import build_report
    build_report(rows, tmp_path, seeds=list(seeds), budget=TINY, selection=selection,
                 quick=False, figures=False)
    with open(tmp_path / "summary.csv") as fh:
        return {r["claim"]: r["verdict"] for r in csv.DictReader(fh)}


def test_apso_goal_miss_counts_only_where_aiwpso_reaches_its_goal(tmp_path):
    paper = ("controls", "random")
    rows = []
    for s in (1, 2, 3):
        rows += [_row(seed=s), _row("apso", seed=s),
                 # The paper's setup: APSO misses by 19 m, but AIWPSO by 941 m.
                 _row(variant=paper, seed=s, goal_deviation_ugv_m=941.0 + s),
                 _row("apso", paper, seed=s, goal_deviation_ugv_m=19.0 + s)]
    v = _verdicts(tmp_path, rows, ["exp7"])["APSO misses the goal (UGV / UAV), AIWPSO does not"]
    assert not v.startswith("Supported"), v
    assert "943.00 m" in v and "cannot be judged" in v, v
    # Where AIWPSO does reach its goal, APSO's miss supports the claim.
    rows = [r for r in rows if r["encoding"] != "controls"]
    rows += [_row(variant=paper, seed=s) for s in (1, 2, 3)]
    rows += [_row("apso", paper, seed=s, goal_deviation_ugv_m=19.0) for s in (1, 2, 3)]
    v = _verdicts(tmp_path, rows, ["exp7"])["APSO misses the goal (UGV / UAV), AIWPSO does not"]
    assert v.startswith("Supported with controls/random only"), v


def _sensitivity_rows(factors, noise):
    """Every weight group's runs: each term rises linearly over the groups to `factors`
    (max / min) and every seed multiplies it by its `noise`."""
    rows = []
    for g in range(1, 8):
        for s, n in enumerate(noise, 1):
            vals = {k: 1000.0 * (1 + (f - 1) * (g - 1) / 6) * n for k, f in factors.items()}
            rows.append(_row(seed=s, group=g, **vals))
    return rows


def test_sensitivity_verdict_weighs_the_gap_against_seed_noise_and_the_papers_size(tmp_path):
    claim = ("Energy and height terms are more sensitive to the weights than the length terms "
             "(variation factors 4.1-7.3 against 2.3)")
    ours = {"F_UAV_H": 1.46, "F_UAV_E": 1.2, "F_UGV_E": 1.09, "F_UGV_D": 1.02, "F_UAV_D": 1.01}
    # 1.09 against 1.02, while the seeds of one group spread by x1.1: noise.
    v = _verdicts(tmp_path, _sensitivity_rows(ours, (0.95, 1.0, 1.05)), ["sensitivity"])[claim]
    assert v.startswith("Not distinguishable from seed noise"), v
    # The same factors with quiet seeds: the order holds, the paper's size (2.3-7.3) does not.
    v = _verdicts(tmp_path, _sensitivity_rows(ours, (1.0, 1.001, 1.002)), ["sensitivity"])[claim]
    assert v.startswith("Order holds, size does not") and "1.01-1.46" in v, v
    theirs = {"F_UAV_H": 7.3, "F_UAV_E": 6.5, "F_UGV_E": 4.1, "F_UGV_D": 2.3, "F_UAV_D": 2.3}
    v = _verdicts(tmp_path, _sensitivity_rows(theirs, (1.0, 1.001, 1.002)), ["sensitivity"])[claim]
    assert v.startswith("Supported"), v
    swapped = {**theirs, "F_UGV_E": 2.0}
    v = _verdicts(tmp_path, _sensitivity_rows(swapped, (1.0, 1.001, 1.002)), ["sensitivity"])[claim]
    assert v.startswith("Not supported"), v


def test_rank_test_makes_no_test_on_a_sample_of_one_value(tmp_path):
    from agplan.reproduce.stats import rank_test, untested
    same, spread = [5.0] * 5, [6.0, 7.0, 8.0, 9.0, 10.0]
    assert rank_test(same, spread) is None and rank_test(spread, same) is None
    assert untested(same, spread, ("AIWPSO", "PSO")) == "AIWPSO identical on every seed"
    assert rank_test([1.0], spread) is None and "fewer than 2" in untested([1.0], spread)
    t = rank_test([1.0, 2.0, 3.0, 4.0, 5.0], spread)
    assert t is not None and t["p"] < 0.05 and untested([1.0, 2.0], spread) is None
    # The verdicts and the table say so instead of quoting the tie correction's p.
    seeds = [1, 2, 3, 4, 5]
    rows = [_row(seed=s, F=900.0) for s in seeds]
    rows += [_row("pso", seed=s, F=1000.0 + s) for s in seeds]
    v = _verdicts(tmp_path, rows, ["exp5"], seeds)["AIWPSO's F is below standard PSO's"]
    assert "AIWPSO identical on every seed" in v and "p =" not in v, v
    assert "AIWPSO identical on every seed" in (tmp_path / "report.md").read_text()


def test_an_incomplete_or_unreadable_job_folder_is_pending_and_replaced(tmp_path):
    from agplan.reproduce.jobs import JobOutput, clean_stale, write_job
    runs = tmp_path / "runs"
    jobs = [Job(1, "aiwpso", s, "tracker", "guided", 4, 3, 2) for s in (1, 2, 3)]
    good = {"result.json": b'{"status": "ok", "feasible": true}', "trajectory.csv": b"t\n0\n"}
    write_job(runs, JobOutput(jobs[0].name, files=good))
    # A crash left a folder without result.json, another with a truncated one.
    (runs / jobs[1].name).mkdir()
    (runs / jobs[1].name / "trajectory.csv").write_text("t\n")
    (runs / jobs[2].name).mkdir()
    (runs / jobs[2].name / "result.json").write_text('{"status": "o')
    assert pending(jobs, runs) == jobs[1:]
    assert [r["job"] for r in load_rows(runs, jobs)] == [jobs[0].name]
    for j in jobs[1:]:
        write_job(runs, JobOutput(j.name, files=good))
        assert sorted(p.name for p in (runs / j.name).iterdir()) == ["result.json", "trajectory.csv"]
    assert not pending(jobs, runs)
    # Scratch folders of a dead writer go; those of a live process stay.
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True).stdout.strip()
    for name in (f".x.tmp-{dead}", f".x.old-{dead}", f".y.tmp-{os.getppid()}"):
        (runs / name).mkdir()
        (runs / name / "result.json").write_text("{}")
    assert sorted(clean_stale(runs)) == [f".x.old-{dead}", f".x.tmp-{dead}"]
    assert (runs / f".y.tmp-{os.getppid()}").is_dir()


@pytest.mark.slow
def test_a_failing_job_is_reported_and_the_others_go_on(tmp_path, monkeypatch, capsys):
    import agplan.planners
    import agplan.reproduce as rp
    good = Job(1, "aiwpso", 1, "tracker", "guided", 4, TINY.particles, TINY.iterations)
    bad = replace(good, encoding="bogus")     # passes the job list, raises in the planner
    rrt = Job(1, "rrtstar", 1)
    monkeypatch.setattr(rp, "jobs_for", lambda selection, seeds, budget: [bad, good, rrt])
    real_get = agplan.planners.get

    def get(name):   # a build without OMPL
        if name == "rrtstar":
            raise ValueError("planner 'rrtstar' is not available in this build: no OMPL")
        return real_get(name)

    monkeypatch.setattr(agplan.planners, "get", get)
    out = tmp_path / "r"
    assert main(["reproduce", "--out", str(out), "--seeds", "1", "--only", "exp1",
                 "--no-figures"]) == 1
    err = capsys.readouterr().err
    assert "1 job(s) failed" in err and bad.name in err
    assert not pending([good], out / "runs") and pending([bad], out / "runs") == [bad]
    report = (out / "report.md").read_text()
    assert f"job `{bad.name}` failed: ValueError" in report and "bogus" in report
    assert "planner `rrtstar` skipped" in report and "no OMPL" in report
    assert rrt.name not in report
    # The executor alone: the failure is returned, the good job written.
    failed = run_local([bad, good], tmp_path / "runs", 1, lambda: False)
    assert [n for n, _ in failed] == [bad.name]
    assert not pending([good], tmp_path / "runs")


def test_ctrl_c_while_the_report_is_built_still_exits_130(tmp_path, monkeypatch, capsys):
    import agplan.reproduce as rp

    def reproduce(out, **kw):   # the signal arrives after the last poll of stop_requested
        os.kill(os.getpid(), signal.SIGINT)
        return Path(out) / "report.md"

    monkeypatch.setattr(rp, "reproduce", reproduce)
    assert main(["reproduce", "--out", str(tmp_path / "r"), "--seeds", "1"]) == 130
    assert "interrupted" in capsys.readouterr().err


def test_dask_poll_survives_distributeds_timeout_and_writes_its_jobs_before_a_stop(
        tmp_path, monkeypatch):
    distributed = pytest.importorskip("distributed")
    from agplan.reproduce.execute import Interrupted
    from agplan.reproduce.jobs import JobOutput

    class OldTimeout(Exception):   # asyncio's TimeoutError before Python 3.11
        pass

    class Future:
        def __init__(self, key, job):
            self.key, self.job = key, job

        def result(self):
            return JobOutput(self.job.name, files={"result.json": b"{}"}, summary="ok")

    class Client:
        def submit(self, fn, job, threads, key, pure):
            return Future(key, job)

        def cancel(self, futures):
            pass

    polls = []

    def wait(fs, timeout, return_when):
        polls.append(len(fs))
        if len(polls) == 1:
            raise OldTimeout()
        return {fs[0]}, set(fs[1:])

    monkeypatch.setattr(distributed, "Client", Client)
    monkeypatch.setattr(distributed, "wait", wait)
    monkeypatch.setattr(distributed, "TimeoutError", OldTimeout)
    jobs = [Job(1, "aiwpso", s, "tracker", "guided", 4, 3, 2) for s in (1, 2)]
    # Ctrl-C arrives while the first job's result comes in: it is written all the same.
    with pytest.raises(Interrupted):
        run_dask(jobs, tmp_path, Client(), stop_requested=lambda: len(polls) >= 2)
    assert polls == [2, 2]
    assert pending(jobs, tmp_path) == jobs[1:]


def test_sub_millimetre_goal_deviations_are_compared_in_metres(tmp_path):
    rows = []
    for s in (1, 2, 3):
        rows += [_row(seed=s, goal_deviation_ugv_m=1e-4, goal_deviation_uav_m=0.5),
                 _row("apso", seed=s, goal_deviation_ugv_m=4e-4, goal_deviation_uav_m=1.0)]
    _verdicts(tmp_path, rows, ["exp7"])
    with open(tmp_path / "exp7.csv") as fh:
        got = {r["quantity"]: r for r in csv.DictReader(fh)
               if (r["encoding"], r["init"]) == ("tracker", "guided")}
    ugv = got["goal_deviation_ugv_m"]
    assert ugv["change_pct"] == "" and float(ugv["change_m"]) == pytest.approx(-3e-4)
    assert "-0.0003 m" in (tmp_path / "report.md").read_text()
    assert float(got["goal_deviation_uav_m"]["change_pct"]) == pytest.approx(-50.0)


def test_verdicts_count_the_seeds_that_were_tested(tmp_path):
    seeds = [1, 2, 3, 4, 5]
    # Two of AIWPSO's five seeds are infeasible: the test compares 3 against 5.
    rows = [_row(seed=s, F=900.0 + s, feasible=s > 2) for s in seeds]
    rows += [_row("pso", seed=s, F=1000.0 + s) for s in seeds]
    v = _verdicts(tmp_path, rows, ["exp5"], seeds)["AIWPSO's F is below standard PSO's"]
    assert "3 / 5 seeds" in v and "5 seeds each" not in v, v


def test_no_ratio_to_an_infeasible_ipopt_plan(tmp_path):
    rows = [_row(seed=s, F=1000.0) for s in (1, 2)]
    for feasible in (True, False):
        ipopt = _row("ipopt", None, seed=0, F=800.0, feasible=feasible)
        _verdicts(tmp_path, rows + [ipopt], ["exp1", "ipopt"], (1, 2))
        with open(tmp_path / "planners.csv") as fh:
            got = [r["F_over_ipopt"] for r in csv.DictReader(fh) if r["planner"] == "aiwpso"]
        assert got == (["1.25"] if feasible else [""]), (feasible, got)
        with open(tmp_path / "summary.csv") as fh:
            v = [r["verdict"] for r in csv.DictReader(fh) if "ceiling" in r["claim"]]
        assert v and v[0].startswith("Measured" if feasible else "Not measured"), v


def test_pchip_claim_is_judged_on_pchip_not_on_the_path_smoothing(tmp_path):
    # The default (tracker) plans are smoothed by the path method: the Sec. 5.4 claim about
    # PCHIP is judged on the paper's set-up, and the default's column says why it is not.
    paper = ("controls", "random")
    rows = []
    for s in (1, 2, 3):
        for v, method, after in ((("tracker", "guided"), "path", 9.8), (paper, "pchip", 4.0)):
            rows += [_row(variant=v, seed=s, smoothing="smoothed_after_projection",
                          smoothing_method=method, heading_change_ugv_rad=after + 0.01 * s,
                          heading_change_uav_rad=after + 0.01 * s),
                     _row(variant=v, seed=s, smooth=False, smoothing="off",
                          heading_change_ugv_rad=10.0, heading_change_uav_rad=10.0)]
    from agplan.reproduce.summary import build_report
    build_report(rows, tmp_path, seeds=[1, 2, 3], budget=TINY, selection=["exp6"],
                 quick=False, figures=False)
    with open(tmp_path / "summary.csv") as fh:
        claim = next(r for r in csv.DictReader(fh) if "PCHIP smoothing lowers Δθ_UGV" in r["claim"])
    assert "controls/random" in claim["verdict"] and "path method" in claim["verdict"], claim
    report = (tmp_path / "report.md").read_text()
    assert "(path smoothing)" in report and "smoothed_after_projection (path)" in report


def test_summary_holds_short_verdicts_that_agree_with_their_sentences(tmp_path):
    """The summary table: a word or two per verdict, the sentences numbered below it; the
    PCHIP row says where smoothing returned the raw plan (its +0.0 %) and judges on the
    variant that smoothed; no verdict is both "Not supported" and "untested"; the APSO
    goal miss has no ratio; the link to docs/model.md works from a folder anywhere."""
    paper = ("controls", "random")
    rows = []
    for s in (1, 2, 3):
        for v, smoothed, raw in ((("tracker", "guided"), "fallback_raw", 10.0),
                                 (paper, "smoothed", 10.0)):
            rows += [_row(variant=v, seed=s, smoothing=smoothed, smooth=True,
                          heading_change_ugv_rad=raw if smoothed != "smoothed" else 9.0 + 0.01 * s,
                          heading_change_uav_rad=raw if smoothed != "smoothed" else 9.5 + 0.01 * s),
                     _row(variant=v, seed=s, smooth=False, smoothing="off",
                          heading_change_ugv_rad=raw, heading_change_uav_rad=raw)]
        rows += [_row("apso", seed=s, goal_deviation_ugv_m=19.0)]
    out = tmp_path / "elsewhere" / "rep"
    from agplan.reproduce.summary import build_report
    build_report(rows, out, seeds=[1, 2, 3], budget=TINY, selection=["exp6", "exp7"],
                 quick=False, figures=False)
    report = (out / "report.md").read_text()
    summary = report.split("## Summary", 1)[1].split("## Tables", 1)[0]
    table = [line for line in summary.splitlines() if line.startswith("|")]
    header = [c.strip() for c in table[0].strip("|").split("|")]
    assert header[-1] == "verdict" and "ratio ours/paper" not in header
    cells = [[c.strip() for c in line.strip("|").split("|")] for line in table[2:]]
    assert all(len(r[-1]) <= 40 for r in cells), [r[-1] for r in cells]
    pchip = next(r for r in cells if "PCHIP smoothing lowers Δθ_UGV" in r[2])
    assert pchip[4] == "+0.0 % (raw returned)" and pchip[5].startswith("-")
    k = pchip[0]
    sentence = re.search(rf"^{k}\. (.*)$", summary, re.M).group(1)
    assert "controls/random" in sentence and sentence.startswith(pchip[6])
    with open(out / "summary.csv") as fh:
        got = list(csv.DictReader(fh))
    assert not [r["verdict"] for r in got
                if r["verdict"].startswith("Not supported") and "untested" in r["verdict"]]
    miss = next(r for r in got if r["claim"].startswith("APSO misses the goal"))
    assert miss["ratio"] == ""
    import agplan.reproduce.summary as summary_module
    if (Path(summary_module.__file__).resolve().parents[3] / "docs" / "model.md").is_file():
        # run from the sources: a link relative to the output folder that resolves
        link = re.search(r"\[docs/model\.md\]\(([^)]+)\)", report).group(1)
        assert (out / link).resolve() == (Path(__file__).parents[1] / "docs" / "model.md").resolve()
    else:   # an installed package carries no docs/: the report names the file instead
        assert "docs/model.md of the agplan sources" in report


def test_untested_opposite_direction_is_said_as_such():
    from agplan.reproduce.summary import _direction_verdict
    v = _direction_verdict("F", -10.0, +4.0, None, "one seed")
    assert v.startswith("Opposite direction, untested (one seed)"), v
    assert _direction_verdict("F", -10.0, 0.01, None).startswith("No measurable change")


# ---------------------------------------------------------------- the page from made-up rows

def _every_part_rows():
    """Rows for every part of the report, three seeds: Experiments 1-4, the four variants
    of AIWPSO, PSO and APSO (with histories), raw plans, the seven weight groups, final
    swarms that trade energy against length, RRT* and an IPOPT plan."""
    from agplan.reproduce.jobs import VARIANTS
    e = np.linspace(1.0, 2.0, 12)
    swarm = {"F_UAV_E": list(1000 * e), "F_UGV_E": list(500 * e),
             "F_UAV_D": list(3000 / e), "F_UGV_D": list(2000 / e)}
    rows = [_row("ipopt", None, seed=0, F=800.0)]
    for s in (1, 2, 3):
        rows += [_row(experiment=x, seed=s, F=1000.0 + 10 * x + s) for x in (2, 3, 4)]
        rows += [_row("rrtstar", None, seed=s, F=1500.0 + s, F_UGV_D=900.0 + s)]
        for v in VARIANTS:
            hist = [2000.0 + s, 1500.0, 1000.0 + s]
            rows += [_row(variant=v, seed=s, F=900.0 + s, history=hist, swarm_terms=swarm,
                          heading_change_ugv_rad=9.0 + 0.01 * s),
                     _row(variant=v, seed=s, smooth=False, heading_change_ugv_rad=10.0 + s),
                     _row("pso", v, seed=s, F=1100.0 + s, history=[h * 1.2 for h in hist]),
                     _row("apso", v, seed=s, F=1200.0 + s, goal_deviation_ugv_m=19.0 + s)]
            if v in VARIANTS[:2]:
                rows += [_row(variant=v, seed=s, group=g, F_UAV_E=1000.0 * g, F_UGV_E=500.0 * g,
                              F_UGV_D=1000.0 / g, F_UAV_D=2000.0 / g)
                         for g in (1, 2, 3, 5, 6, 7)]
    return rows


def test_the_report_holds_every_part_in_order_and_only_the_parts_selected(tmp_path):
    from agplan.reproduce import SELECTIONS
    from agplan.reproduce.summary import build_report
    rows = _every_part_rows()
    out = tmp_path / "all"
    build_report(rows, out, seeds=[1, 2, 3], budget=TINY, selection=list(SELECTIONS),
                 quick=False, wall_s=12.0, figures=False,
                 failed=[("e1_bad", "ValueError: encoding 'bogus'\ntraceback")],
                 skipped={"nlp": "no CasADi"})
    report = (out / "report.md").read_text()
    assert re.findall(r"^## (.*)$", report, re.M) == ["Not in this report", "Summary", "Tables"]
    assert "Wall time 12 s." in report and "parts: exp1, exp2" in report
    assert "- job `e1_bad` failed: ValueError: encoding 'bogus'" in report and "traceback" not in report
    assert "- planner `nlp` skipped: no CasADi" in report
    tables = ["summary", "planners", "table6", "table4", "sensitivity_factors", "pareto", "exp5",
              "exp6", "exp7", "rrtstar"]
    assert re.findall(r"^CSV: \[(\w+)\.csv\]", report, re.M) == tables
    with open(out / "summary.csv") as fh:
        claims = list(csv.DictReader(fh))
    # Per experiment two claims, then Table 4's two, Fig. 9's, PSO's three, PCHIP's two,
    # APSO's six, RRT*'s three and the ceiling.
    assert [c["section"] for c in claims] == (
        ["5.2", "5.2"] + ["5.2 (Table 6)", "5.2"] * 3 + ["5.2 (Table 4)"] * 2 + ["5.2 (Fig. 9)"]
        + ["5.3"] * 3 + ["5.4"] * 2 + ["5.5"] * 9 + ["-"])
    assert all(c["verdict"] for c in claims)
    for k, c in enumerate(claims, 1):
        assert f"\n{k}. {c['verdict']}\n" in report, k
    verdict = {c["claim"]: c["verdict"] for c in claims}
    assert verdict["The final swarm trades total energy against total length "
                   "(an inverse relation)"].startswith("Supported"), verdict
    assert verdict["AIWPSO plans a feasible cooperative trajectory for Experiment 3 that "
                   "reaches the goal"].startswith("Supported: every seed feasible")
    # Three seeds a side: no rank test gets below p = 0.1.
    v = verdict["AIWPSO's F is below standard PSO's"]
    assert v.startswith("Same direction but not significant") and "3 seeds each" in v, v
    with open(out / "runs.csv") as fh:
        assert len(list(csv.reader(fh))) == len(rows) + 1
    # Experiment 1 alone: its tables and claims, none of the other parts'.
    one = tmp_path / "exp1"
    build_report(rows, one, seeds=[1, 2, 3], budget=TINY, selection=["exp1"], quick=True,
                 figures=False)
    report = (one / "report.md").read_text()
    assert re.findall(r"^## (.*)$", report, re.M) == ["Summary", "Tables"]
    assert re.findall(r"^CSV: \[(\w+)\.csv\]", report, re.M) == ["summary", "planners", "table6"]
    with open(one / "summary.csv") as fh:
        sections = {c["section"] for c in csv.DictReader(fh)}
    # The IPOPT row is there, so the ceiling claim is too: --quick says it is wiring only.
    assert sections == {"5.2", "5.2 (Table 6)", "-"}
    assert not (one / "exp5.csv").exists()


def test_the_comparison_figures_are_drawn_from_the_rows_alone(tmp_path):
    from agplan.reproduce import summary as s
    R = s.Runs(_every_part_rows())
    for draw in (s._fig_pareto, s._fig_convergence, s._fig_sensitivity, s._fig_table6,
                 s._fig_baselines):
        path = draw(R, tmp_path / f"{draw.__name__}.png")
        assert path == tmp_path / f"{draw.__name__}.png", draw.__name__
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", draw.__name__
    # Without final swarms, histories or compared planners those figures are left out.
    bare = s.Runs([_row(seed=1)])
    for draw in (s._fig_pareto, s._fig_convergence, s._fig_baselines):
        assert draw(bare, tmp_path / "none.png") is None, draw.__name__
    assert not (tmp_path / "none.png").exists()
