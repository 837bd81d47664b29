"""scripts/hostile_tour.py stays runnable (the tour itself is run by hand: ~2 min --quick).

The tour is too slow for the default test run; these tests check that it covers every
key of the schema and that its machinery counts what it must, on a few cases.
"""

from __future__ import annotations

from scripts_and_rst import load_script

from gyroctl.config import schema

tour = load_script("hostile_tour")


def test_the_tour_covers_every_key():
    covered = {(c[0], c[1]) for c in tour.config_cases(quick=True, bound=30.0)}
    assert covered == {(s, k) for s, keys in schema().items() for k in keys}
    assert {c[2] for c in tour.config_cases(quick=False, bound=30.0)} >= set(tour.QUICK_VALUES)


def test_a_few_cases_end_cleanly():
    results = tour._config_case(("plant", "m", "int_4301_digits", tour.HUGER, 60.0))
    results += tour._config_case(("sliding", "rho", "nested_600", tour.NESTED, 60.0))
    for r in results:
        assert r["code"] == 2 and not r["escaped"] and not r["traceback_printed"], r
    r = tour._methods_case(("DOP853", "fused", "adaptive", 120.0))
    assert r["code"] == 0 and not r["false_divergence"], r


# --- the newer seams (issue 19) ----------------------------------------------------------

FAMILIES = ("tables", "sensing", "operation", "controller", "scheduler", "config files",
            "messages", "announcements")


def test_the_newer_seams_have_their_families(tmp_path):
    assert tuple(tour.SEAM_FAMILIES) == FAMILIES
    (tmp_path / "q").mkdir()
    (tmp_path / "f").mkdir()
    quick = tour.seam_cases(quick=True, tmp=tmp_path / "q", bound=30.0)
    full = tour.seam_cases(quick=False, tmp=tmp_path / "f", bound=60.0)
    for family in FAMILIES:
        q = {c["case"] for c in quick if c["family"] == family}
        f = {c["case"] for c in full if c["family"] == family}
        assert q and q < f or family == "announcements" and q <= f, family
    names = {c["case"] for c in full}
    for case in ("empty", "header only", "nan", "non-monotonic", "duplicate times", "one row",
                 "100000 rows", "non-UTF-8", "a directory", "/dev/zero", "a missing file",
                 "a relative path, run from another folder",
                 "reloading adaptive_scenario.toml (relative --config) from another folder",
                 "sample_time 1.5e-5 with --t-final 0.2", "rate sine at 1e9 Hz",
                 "allan --t-final 1e-6", "bandwidth --frequencies 0.01",
                 "allan --t-final 99999", "design-check --config a FIFO nobody writes",
                 "design-check --config a TOML bomb of nested inline tables"):
        assert case in names, case
    for command in ("bandwidth", "allan"):
        for w in ("0", "-1", "100000", str(10**29), "abc"):
            assert f"{command} --workers {w}" in names
    commands = {"design-check", "simulate", "compare", "monte-carlo", "bandwidth", "allan"}
    for spelling in ("both,all", "all,adaptive", "adaptive,adaptive"):
        assert {c["argv"][0] for c in quick if c.get("spelling") == spelling} == commands
    by_case = {c["case"]: c for c in full}
    assert by_case["sample_time 1.5e-5 with --t-final 0.2"]["expect"] == (0,)
    assert by_case["rate sine at 1e9 Hz"]["expect"] == (2,)
    assert by_case["/dev/zero"]["memory"] and by_case["/dev/zero"]["mode"] == "process"


def test_the_schedulers_are_loopback_only(tmp_path):
    from urllib.parse import urlsplit

    addresses = set()
    for c in tour.scheduler_cases(quick=False, tmp=tmp_path, bound=60.0):
        address = c["argv"][c["argv"].index("--scheduler") + 1]
        addresses.add(address)
        host = urlsplit(address).hostname if "://" in address else None
        assert host in (None, "127.0.0.1", "x"), address
        assert c["max_seconds"] == 10.0 and c["expect"] == (2,) and c["names"] == ("--scheduler",)
    assert addresses == set(tour.SCHEDULERS)


GOOD = {"code": 2, "escaped": None, "traceback_printed": False, "timeout": False,
        "seconds": 0.5, "stderr": "gyroctl: error: rate.file: cannot read x: Is a directory"}


def test_classify_tells_good_from_bad():
    spec = {"expect": (2,), "names": ("rate.file",)}
    assert tour.classify(GOOD, spec) == []
    assert tour.classify({**GOOD, "code": 0, "stderr": ""}, spec) == ["wrong verdicts"]
    wrong_key = {**GOOD, "stderr": "gyroctl: error: simulation.n_points: expected ..."}
    spec = {"expect": (2,), "names": ("--t-final",), "blames_not": ("simulation.n_points",)}
    assert tour.classify(wrong_key, spec) == ["errors naming the wrong key"]
    assert tour.classify({**wrong_key, "stderr": "gyroctl: error: --t-final: too short"},
                         spec) == []
    slow = {"expect": (2,), "names": ("--scheduler",), "max_seconds": 10.0}
    ok = {**GOOD, "seconds": 3.0, "stderr": "gyroctl: error: --scheduler: cannot reach"}
    assert tour.classify(ok, slow) == []
    assert tour.classify({**ok, "seconds": 31.0}, slow) == ["slow failures"]
    assert tour.classify({**GOOD, "code": None, "timeout": True, "seconds": 15.0, "stderr": ""},
                         slow) == ["slow failures"]  # and counted as a run past the bound
    memory = {"expect": (2,), "names": ("--config",), "memory": 2**30}
    assert tour.classify({**GOOD, "stderr": "gyroctl: error: --config: cannot read"},
                         memory) == []
    crash = {**GOOD, "code": 4, "stderr": "gyroctl: internal error, please report: MemoryError"}
    assert tour.classify(crash, memory) == ["unbounded reads"]
    workers = {"expect": (0, 2), "names": ("--workers",), "workers_limit": 2}
    assert tour.classify({**GOOD, "code": 0, "workers": 2}, workers) == []
    assert tour.classify({**GOOD, "code": None, "stopped": True, "workers": 9},
                         workers) == ["workers beyond the CPUs"]
    announce = {"expect": (0, 2), "announce": 10.0}
    assert tour.classify({**GOOD, "code": None, "stopped": True, "silent": False}, announce) == []
    assert tour.classify({**GOOD, "code": None, "stopped": True, "silent": True},
                         announce) == ["silent long runs"]
    counts = tour.tally([{**GOOD, "defects": ["wrong verdicts"]}, GOOD])
    assert counts["wrong verdicts"] == 1 and counts["silent long runs"] == 0


def test_controller_inconsistencies():
    def o(spelling, command, code):
        return {"family": "controller", "spelling": spelling, "command": command, "code": code}

    outcomes = [o("both,all", "simulate", 0), o("both,all", "allan", 0),
                o("all,adaptive", "simulate", 2), o("all,adaptive", "allan", 0),
                o("adaptive,adaptive", "simulate", 2), o("adaptive,adaptive", "allan", 2)]
    assert tour.controller_inconsistencies(outcomes) == {
        "all,adaptive": {"simulate": "refused", "allan": "accepted"}}
    assert tour.tally(outcomes)["--controller inconsistencies"] == 1


def test_the_seam_machinery_on_real_runs(tmp_path):
    import subprocess
    import time

    case = next(c for c in tour.table_cases(quick=True, tmp=tmp_path, bound=60.0)
                if c["case"] == "a directory")
    r = tour._seam_case(case)
    assert r["code"] == 2 and r["defects"] == [] and "rate.file" in r["stderr"], r
    r = tour.run_process(["presets", "show", "nope"], 60.0)
    assert r["code"] == 2 and not r["timeout"] and r["orphans"] == 0, r
    # the watcher sees a group's workers and ends them all
    proc = subprocess.Popen(["sh", "-c", "sleep 30 & sleep 30 & wait"], start_new_session=True)
    deadline = time.time() + 10
    while tour._workers_of(proc.pid) < 2 and time.time() < deadline:
        time.sleep(0.05)
    assert tour._workers_of(proc.pid) == 2
    assert tour._end_group(proc.pid) == 0
    proc.wait()
    assert tour._group(proc.pid) == [] and proc.returncode == -9
