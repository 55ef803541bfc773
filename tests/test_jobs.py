"""The GPU job scripts of ``experiments/jobs`` (the queue that one time-limited device call runs): their
sequencing, resumes and packs, with a stand-in interpreter whose ``experiments.train`` advances each run
by a fixed number of iterations and whose ``experiments.evaluate`` writes a results file. The questions
the scripts ask of their runs (``experiments.runs finished``, ``latest``, ``finished-states`` and
``best``) go to the real module."""

from __future__ import annotations

import dataclasses
import gzip
import json
import os
import shutil
import subprocess
import sys
import tarfile
import time
import zipfile
from pathlib import Path

import pytest

from experiments import configs, sweep

REPO = Path(__file__).resolve().parents[1]
JOBS = REPO / "experiments" / "jobs"
TRACKING = ("tracking_trot", "tracking_pace", "tracking_canter", "tracking_pronk")

# The stand-ins' common head: -m experiments.runs (the job scripts' questions) is the real module.
FAKE_RUNS_MODULE = """args = sys.argv[1:]
if args[1] == "experiments.runs":
    from experiments.runs import main
    sys.exit(main(args[2:]))"""

# Stands in for python3: -m experiments.runs is the real module; -m experiments.train moves each NAME's
# latest run (or a new run0) FAKE_STEP iterations on towards FAKE_ITERATIONS, rewriting its config.json,
# portable.npz and policy export's iteration and appending a metrics.jsonl line as a real invocation
# does, and -m experiments.evaluate
# writes OUT/results.json.
FAKE_PYTHON = f"""#!{sys.executable}
import json, os, sys
from pathlib import Path
import numpy as np

{FAKE_RUNS_MODULE}
module, rest = args[1], args[2:]
with open(os.environ["FAKE_CALLS"], "a") as calls:
    calls.write(" ".join(args[1:]) + "\\n")
if module == "experiments.train":
    names = []
    while rest and not rest[0].startswith("--"):
        names.append(rest.pop(0))
    runs = Path(rest[rest.index("--runs-dir") + 1])
    target = int(os.environ["FAKE_ITERATIONS"])
    for name in names:
        # latest_run's and trained_iteration's rules, restated: importing them would put jax in every call.
        dirs = sorted(runs.glob(name + "/*/config.json"), key=lambda p: p.stat().st_mtime_ns)
        run = dirs[-1].parent if dirs else runs / name / "run0"
        (run / "tb").mkdir(parents=True, exist_ok=True)
        (run / "tb" / "events").write_text("not packed")
        (run / "policy").mkdir(exist_ok=True)
        export = run / "policy" / "policy.json"
        done = 0
        if (run / "portable.npz").is_file():
            done = int(np.load(run / "portable.npz")[".iteration"])
        elif export.is_file():
            done = json.loads(export.read_text())["iteration"]
        if done >= target:
            print(f"{{run}} has finished: iteration {{done}} of {{target}}")
            continue
        done = min(target, done + int(os.environ["FAKE_STEP"]))
        (run / "config.json").write_text(json.dumps({{"name": name, "iterations": target}}))
        np.savez(run / "portable.npz", **{{".iteration": np.int64(done)}})
        export.write_text(json.dumps({{"iteration": done}}))
        with open(run / "metrics.jsonl", "a") as metrics:
            metrics.write(json.dumps({{"iteration": done}}) + "\\n")
        print(f"{{name}} it {{done:5d}}/{{target}} | fake")
elif module == "experiments.evaluate":
    out = Path(rest[rest.index("--out") + 1])
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps({{"run": rest[0]}}))
"""


@pytest.fixture
def queue(tmp_path):
    """``run(budget, runs_dir, state_dir=None, **extra_env) -> (stdout, packs_dir)``: one call of
    gpu_queue.sh with the stand-in interpreter (3 iterations to train, 2 per call) and ``extra_env`` added
    to its environment, its packs in a fresh folder per call."""
    fake = tmp_path / "python"
    fake.write_text(FAKE_PYTHON)
    fake.chmod(0o755)
    calls = tmp_path / "calls.log"
    count = iter(range(100))

    def run(budget, runs_dir, state_dir=None, **extra_env):
        packs = tmp_path / f"packs{next(count)}"
        env = dict(
            os.environ,
            PYTHON=str(fake),
            PYTHONPATH=str(REPO),
            OUT=str(packs),
            FAKE_CALLS=str(calls),
            JAX_PLATFORMS="cpu",
            JAX_COMPILATION_CACHE_DIR=f"{runs_dir}_jax_cache",  # each machine its own (none unless made)
        )
        env |= {"FAKE_ITERATIONS": "3", "FAKE_STEP": "2", **extra_env}
        env.pop("STATE_DIR", None)
        if state_dir is not None:
            env["STATE_DIR"] = str(state_dir)
        done = subprocess.run(
            ["bash", str(JOBS / "gpu_queue.sh"), str(budget), str(runs_dir)],
            env=env,
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert done.returncode == 0, done.stdout + done.stderr
        return done.stdout, packs

    run.calls = calls
    return run


def packed_names(pack: Path) -> set[str]:
    with tarfile.open(pack) as tar:
        return set(tar.getnames())


def test_queue_brings_the_compile_cache_back_and_a_fresh_machine_starts_from_it(queue, tmp_path):
    """Beside the packs comes the compile cache (OUT/jax_cache.tgz); given as STATE_DIR, a fresh machine
    unpacks it into its cache, not as a run, and resumes the runs from the packs."""
    (tmp_path / "machine1_jax_cache").mkdir()
    (tmp_path / "machine1_jax_cache" / "entry").write_bytes(b"compiled")
    out, packs = queue(1000, tmp_path / "machine1")
    assert sorted(p.name for p in packs.glob("*.tgz")) == sorted(
        ["jax_cache.tgz", *(f"{n}.tgz" for n in TRACKING)]
    )
    out, _ = queue(1000, tmp_path / "machine2", state_dir=packs)
    assert "restored the compile cache (1 entries)" in out and "restored jax_cache" not in out
    assert (tmp_path / "machine2_jax_cache" / "entry").read_bytes() == b"compiled"
    assert "restored tracking_trot" in out and not (tmp_path / "machine2" / "entry").exists()


def test_a_pack_over_the_split_size_comes_in_two_and_a_fresh_machine_joins_them(queue, tmp_path):
    """A pack over PACK_SPLIT_BYTES (amp_baseline's 14.8 MB state plus its growing metrics would pass the
    16 MiB a call brings back) is split: NAME.tgz without metrics.jsonl and the log, NAME.metrics.tgz with
    them. A fresh machine given both restores the run whole and resumes it, its metrics continued; a
    machine that has the run already keeps its own."""
    env = {"PROTOCOLS": "", "TRACKING": "", "EXPERIMENTS": "amp_baseline", "FAKE_ITERATIONS": "6"}
    out, packs = queue(1000, tmp_path / "machine1", PACK_SPLIT_BYTES="1", **env)
    assert "packed amp_baseline in two" in out
    assert sorted(p.name for p in packs.glob("*.tgz")) == ["amp_baseline.metrics.tgz", "amp_baseline.tgz"]
    main = packed_names(packs / "amp_baseline.tgz")
    assert "amp_baseline/run0/portable.npz" in main and "amp_baseline/run0/config.json" in main
    assert not any(n.endswith("metrics.jsonl") or n.startswith("logs/") for n in main)
    assert packed_names(packs / "amp_baseline.metrics.tgz") == {
        "amp_baseline/run0/metrics.jsonl",
        "logs/amp_baseline.log",
    }
    # A fresh machine joins the two and resumes at 2; under the split size the next pack is one file.
    out, packs = queue(1000, tmp_path / "machine2", state_dir=packs, **env)
    assert "restored amp_baseline from" in out and "restored amp_baseline's metrics from" in out
    metrics = (tmp_path / "machine2/amp_baseline/run0/metrics.jsonl").read_text().splitlines()
    assert [json.loads(line)["iteration"] for line in metrics] == [2, 4]
    assert sorted(p.name for p in packs.glob("*.tgz")) == ["amp_baseline.tgz"]
    assert "amp_baseline/run0/metrics.jsonl" in packed_names(packs / "amp_baseline.tgz")
    # machine1 still has its run (at 2): a metrics pack alone is not unpacked over it.
    (tmp_path / "stale").mkdir()
    shutil.copy(tmp_path / "packs0" / "amp_baseline.metrics.tgz", tmp_path / "stale")
    out, _ = queue(1000, tmp_path / "machine2", state_dir=tmp_path / "stale", **env)
    assert "restored" not in out
    metrics = (tmp_path / "machine2/amp_baseline/run0/metrics.jsonl").read_text().splitlines()
    assert [json.loads(line)["iteration"] for line in metrics] == [2, 4, 6]


def test_queue_without_evaluation_trains_in_a_short_call(queue, tmp_path):
    """PROTOCOLS="": no evaluation to keep time for, so a call of 150 s trains (the last 30 s for the
    checkpoint and the pack, 90 s for the start and the compile); 110 s is too short and waits."""
    env = {"PROTOCOLS": "", "TRACKING": "", "EXPERIMENTS": "apex_baseline"}
    out, _ = queue(110, tmp_path / "machine1", **env)
    assert "apex_baseline waits for the next call" in out
    out, packs = queue(150, tmp_path / "machine1", **env)
    assert "train_and_evaluate.sh apex_baseline" in out and (packs / "apex_baseline.tgz").is_file()


def test_queue_resumes_across_calls_and_machines(queue, tmp_path):
    # Call 1: the tracking runs get 2 of their 3 iterations; the queue stops there and packs all four.
    out, packs = queue(1000, tmp_path / "machine1")
    assert "tracking not finished: call again" in out
    assert sorted(p.name for p in packs.glob("*.tgz")) == sorted(f"{n}.tgz" for n in TRACKING)
    names = packed_names(packs / "tracking_trot.tgz")
    assert {"tracking_trot/run0/config.json", "tracking_trot/run0/portable.npz", "logs/tracking.log"} <= names
    assert not any("/tb" in n for n in names)  # TensorBoard files stay on the machine

    # Call 2, on a fresh machine given call 1's packs and under 240 s: the tracking runs resume at 2 and
    # finish; apex_baseline (the default EXPERIMENTS) would not fit with its evaluation, so it waits.
    out, packs = queue(239, tmp_path / "machine2", state_dir=packs)
    assert out.count("restored tracking_") == 4
    assert "tracking finished" in out and "apex_baseline waits for the next call" in out
    assert not (tmp_path / "machine2/apex_baseline").exists()
    names = packed_names(packs / "tracking_trot.tgz")  # finished: its export, without its state
    assert "tracking_trot/run0/policy/policy.json" in names and "tracking_trot/run0/portable.npz" not in names

    # Call 3, same machine: tracking is skipped; apex_baseline starts and gets 2 of its 3 iterations.
    out, packs = queue(1000, tmp_path / "machine2")
    assert "tracking_one_gpu" not in out and "apex_baseline not finished: call again" in out
    assert sorted(p.name for p in packs.glob("*.tgz")) == ["apex_baseline.tgz"]

    # Call 4: apex_baseline finishes and is evaluated; the queue is done.
    out, packs = queue(1000, tmp_path / "machine2")
    assert "queue done" in out
    assert (tmp_path / "machine2/apex_baseline/run0/evaluation/results.json").is_file()
    names = packed_names(packs / "apex_baseline.tgz")
    assert (
        "apex_baseline/run0/evaluation/results.json" in names
        and "apex_baseline/run0/portable.npz" not in names
    )
    # Its pack, carried to a fresh machine without the state, is finished there: nothing trains.
    out, _ = queue(1000, tmp_path / "machine4", state_dir=packs, TRACKING="")
    assert "restored apex_baseline" in out and "queue done" in out and "train_and_evaluate" not in out

    # A fresh machine with TRACKING="" (the policies trained elsewhere) goes straight to the experiments.
    out, _ = queue(1000, tmp_path / "machine3", TRACKING="")
    assert "tracking" not in out and "apex_baseline not finished: call again" in out
    assert not (tmp_path / "machine3/tracking_trot").exists()

    calls = queue.calls.read_text().splitlines()
    tracking = [c for c in calls if c.startswith("experiments.train tracking_trot")]
    assert len(tracking) == 2 and all("--continue --time-limit" in c for c in tracking)
    # Each tracking job gets the call's budget less 75 s for its last iteration, checkpoint and pack.
    assert int(tracking[1].split("--time-limit ")[1].split()[0]) <= 239 - 75
    assert sum(c.startswith("experiments.train apex_baseline") for c in calls) == 3  # none on machine4
    run = tmp_path / "machine2/apex_baseline/run0"
    assert [c for c in calls if c.startswith("experiments.evaluate")] == [
        f"experiments.evaluate {run} --protocols grid9 reference --out {run}/evaluation"
    ]


def test_queue_with_no_protocols_trains_only_and_keeps_no_evaluation_time(queue, tmp_path):
    """PROTOCOLS="" (evaluations on the CPU from the packs): the training gets the call's budget less
    30 s, a finished run is not evaluated, and the next call skips it."""
    common = {"TRACKING": "", "EXPERIMENTS": "ablation_b", "PROTOCOLS": ""}
    out, _ = queue(1000, tmp_path / "m", **common)
    assert "ablation_b not finished: call again" in out
    out, packs = queue(1000, tmp_path / "m", **common)
    assert "evaluate its export elsewhere" in out and "queue done" in out
    assert (packs / "ablation_b.tgz").is_file()
    out, _ = queue(1000, tmp_path / "m", **common)  # finished: nothing to train or evaluate
    assert "queue done" in out and "train_and_evaluate" not in out
    calls = queue.calls.read_text().splitlines()
    assert not any(c.startswith("experiments.evaluate") for c in calls)
    trains = [c for c in calls if c.startswith("experiments.train ablation_b")]
    assert len(trains) == 2 and int(trains[0].split("--time-limit ")[1].split()[0]) > 1000 - 170
    assert not list((tmp_path / "m/ablation_b/run0").glob("evaluation"))


def test_queue_trains_a_group_as_one_program_and_packs_each(queue, tmp_path):
    """EXPERIMENTS="data_r1+data_r2": one train command for both (one vmapped program), a pack and an
    evaluation each, and a finished, evaluated group is skipped by the next call."""
    common = {"TRACKING": "", "EXPERIMENTS": "data_r1+data_r2"}
    out, packs = queue(1000, tmp_path / "m", **common)
    assert "data_r1+data_r2 not finished: call again" in out
    assert sorted(p.name for p in packs.glob("*.tgz")) == ["data_r1.tgz", "data_r2.tgz"]
    assert "data_r2/run0/portable.npz" in packed_names(packs / "data_r2.tgz")
    assert "logs/data_r1+data_r2.log" in packed_names(packs / "data_r1.tgz")
    out, packs = queue(1000, tmp_path / "m", **common)
    assert "queue done" in out
    for name in ("data_r1", "data_r2"):
        assert (tmp_path / f"m/{name}/run0/evaluation/results.json").is_file()
        assert f"{name}/run0/evaluation/results.json" in packed_names(packs / f"{name}.tgz")
    out, _ = queue(1000, tmp_path / "m", **common)
    assert "queue done" in out and "train_and_evaluate" not in out
    calls = queue.calls.read_text().splitlines()
    trains = [c for c in calls if c.startswith("experiments.train")]
    assert len(trains) == 2 and all(
        c.startswith("experiments.train data_r1 data_r2 --runs-dir") for c in trains
    )
    # Each of the two keeps 170 s for its evaluation.
    assert int(trains[0].split("--time-limit ")[1].split()[0]) <= 1000 - 2 * 170
    evaluated = sorted(c.split()[1] for c in calls if c.startswith("experiments.evaluate"))
    assert evaluated == [str(tmp_path / "m/data_r1/run0"), str(tmp_path / "m/data_r2/run0")]


# Stands in for python3 in sweep.sh: -m experiments.runs is the real module; -m experiments.sweep NAME
# --runs-dir RUNS ... continues the sweep it finds under RUNS/sweeps/NAME (saying so) or writes one of
# FAKE_VARIANTS variants, each at iteration FAKE_DONE of 2 (its export's), with FAKE_STATE_MB of
# incompressible portable state, an Orbax checkpoint and a TensorBoard file; then it sleeps
# FAKE_EVALUATION_S when that is set.
FAKE_SWEEP_PYTHON = f"""#!{sys.executable}
import json, os, sys
from pathlib import Path

{FAKE_RUNS_MODULE}
name, rest = args[2], args[3:]
root = Path(rest[rest.index("--runs-dir") + 1]) / "sweeps" / name
found = sorted(root.glob("*/sweep.json"))
if found:
    print(f"continued {{found[-1].parent}}")
    sys.exit(0)
sweep = root / "2026-12-21_00-00-00"
for k in range(int(os.environ["FAKE_VARIANTS"])):
    run = sweep / f"v{{k}}"
    for sub in ("checkpoints/2", "tb", "policy"):
        (run / sub).mkdir(parents=True)
    (run / "checkpoints/2/state").write_text("not packed")
    (run / "tb/events").write_text("not packed")
    (run / "config.json").write_text(json.dumps({{"iterations": 2}}))
    (run / "policy/policy.json").write_text(json.dumps({{"iteration": int(os.environ["FAKE_DONE"])}}))
    (run / "portable.npz").write_bytes(os.urandom(int(float(os.environ["FAKE_STATE_MB"]) * 1e6)))
(sweep / "sweep.json").write_text("{{}}")
(sweep / "sweep.md").write_text("table")
print("trained", flush=True)
if "FAKE_EVALUATION_S" in os.environ:  # an --evaluate that runs past the call's time
    import time
    time.sleep(float(os.environ["FAKE_EVALUATION_S"]))
    print("evaluated")
"""


def _sweep_call(tmp_path, runs, out, variants, state_mb, state_dir=None, done=1, limit=60, **extra_env):
    fake = tmp_path / "python"
    fake.write_text(FAKE_SWEEP_PYTHON)
    fake.chmod(0o755)
    env = dict(os.environ, PYTHON=str(fake), PYTHONPATH=str(REPO), OUT=str(out))
    env |= {"FAKE_VARIANTS": str(variants), "FAKE_STATE_MB": str(state_mb), "FAKE_DONE": str(done)}
    env["JAX_COMPILATION_CACHE_DIR"] = str(runs) + "_jax_cache"  # each fake machine its own cache
    env |= extra_env
    env.pop("STATE_DIR", None)
    if state_dir is not None:
        env["STATE_DIR"] = str(state_dir)
    done = subprocess.run(
        ["bash", str(JOBS / "sweep.sh"), str(limit), str(runs), "trot_pace_canter_pronk", "--vary", "k=1,2"],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    return done.stdout


def test_sweep_packs_in_parts_that_come_back_and_restore_on_another_machine(tmp_path):
    """Three variants of 6 MB state: one archive in two parts of at most 15 MiB (a device call brings
    back files of 16 MiB at most) without checkpoints or TensorBoard files, which a fresh machine given
    them as STATE_DIR unpacks byte for byte and continues; nine variants of 7 MB are refused loudly."""
    out = _sweep_call(tmp_path, tmp_path / "m1", tmp_path / "packs", variants=3, state_mb=6)
    parts = sorted((tmp_path / "packs").glob("sweep_trot_pace_canter_pronk.tgz.part*"))
    assert [p.name[-6:] for p in parts] == ["part00", "part01"]
    assert all(p.stat().st_size <= 15 * 1048576 for p in parts) and "over what a device call" not in out
    assert (tmp_path / "packs" / "sweep_trot_pace_canter_pronk.log").is_file()
    whole = tmp_path / "whole.tgz"
    whole.write_bytes(b"".join(p.read_bytes() for p in parts))
    names = packed_names(whole)
    stamp = "sweeps/trot_pace_canter_pronk/2026-12-21_00-00-00"
    assert {f"{stamp}/sweep.md", f"{stamp}/v2/portable.npz", f"{stamp}/v0/policy/policy.json"} <= names
    assert not any("/checkpoints" in n or "/tb" in n for n in names)

    out = _sweep_call(tmp_path, tmp_path / "m2", tmp_path / "packs2", 3, 6, state_dir=tmp_path / "packs")
    assert "restored 2 part(s) of sweep_trot_pace_canter_pronk.tgz" in out
    assert "continued" in (tmp_path / "packs2" / "sweep_trot_pace_canter_pronk.log").read_text()
    for k in range(3):
        a, b = (tmp_path / m / stamp / f"v{k}" / "portable.npz" for m in ("m1", "m2"))
        assert a.read_bytes() == b.read_bytes()

    out = _sweep_call(tmp_path, tmp_path / "m3", tmp_path / "packs3", variants=9, state_mb=7.4)
    assert "over what a device call brings back" in out


def test_the_compile_cache_comes_back_and_a_fresh_machine_starts_from_it(tmp_path):
    """The call's compile cache comes back as OUT/jax_cache.tgz beside the pack, and a machine given it in
    STATE_DIR starts with the same entries; a cache over 15 MiB is left behind, saying so."""
    cache = tmp_path / "m1_jax_cache"
    (cache / "xla").mkdir(parents=True)
    (cache / "xla" / "entry-a").write_bytes(b"compiled program")
    _sweep_call(tmp_path, tmp_path / "m1", tmp_path / "packs", variants=2, state_mb=0.1)
    assert (tmp_path / "packs" / "jax_cache.tgz").is_file()
    out = _sweep_call(tmp_path, tmp_path / "m2", tmp_path / "packs2", 2, 0.1, state_dir=tmp_path / "packs")
    assert "restored the compile cache (1 entries)" in out
    assert (tmp_path / "m2_jax_cache" / "xla" / "entry-a").read_bytes() == b"compiled program"

    big = tmp_path / "m3_jax_cache"
    big.mkdir()
    (big / "entry-b").write_bytes(os.urandom(16 * 1048576))
    out = _sweep_call(tmp_path, tmp_path / "m3", tmp_path / "packs3", variants=2, state_mb=0.1)
    assert "the compile cache is over 15 MiB" in out and not (tmp_path / "packs3" / "jax_cache.tgz").exists()


def test_a_dry_run_restores_the_state_and_asks_the_continuation_only(tmp_path):
    """DRY_RUN=1: the parts of STATE_DIR are unpacked as for a call, then experiments.sweep is asked
    --continue --dry-run with the job's options; nothing trains, nothing is packed."""
    _sweep_call(tmp_path, tmp_path / "m1", tmp_path / "packs", variants=2, state_mb=0.1)
    fake = tmp_path / "python"
    recorder = f"#!{sys.executable}\nimport sys\nprint('asked', *sys.argv[1:])\n"
    fake.write_text(recorder)
    env = dict(os.environ, PYTHON=str(fake), OUT=str(tmp_path / "out"), STATE_DIR=str(tmp_path / "packs"))
    env["DRY_RUN"] = "1"
    script = [str(JOBS / "sweep.sh"), "60", str(tmp_path / "m2"), "trot_pace_canter_pronk", "--vary", "k=1,2"]
    done = subprocess.run(["bash", *script], env=env, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert "restored 1 part(s) of sweep_trot_pace_canter_pronk.tgz" in done.stdout
    runs = tmp_path / "m2"
    assert (
        f"asked -m experiments.sweep trot_pace_canter_pronk --runs-dir {runs} --continue --dry-run"
        in done.stdout
    )
    assert (runs / "sweeps/trot_pace_canter_pronk/2026-12-21_00-00-00/v1/portable.npz").is_file()
    assert not (tmp_path / "out").exists()


COMMITTED_STATES = sorted((REPO / "artifacts").glob("**/state/sweep_*.tgz.part00"))


@pytest.mark.parametrize("part", COMMITTED_STATES, ids=lambda p: p.parent.parent.name)
def test_a_committed_sweep_state_still_continues_with_this_code(part, tmp_path):
    """A sweep state committed for the next GPU call continues with this code: its variants' saved configs
    are the ones the job asks for, each with its state (a change to a default that the run's config did
    not hold would be refused there, after a machine's start). The job is named in ``state/job`` (e.g.
    ``lateral_floor_pair.sh``); none there: lateral_full_budget.sh, the first such state's."""
    env = dict(os.environ, STATE_DIR=str(part.parent), DRY_RUN="1", PYTHON=sys.executable)
    env["PYTHONPATH"] = str(REPO)
    named = part.parent / "job"
    job = named.read_text().strip() if named.is_file() else "lateral_full_budget.sh"
    script = [str(JOBS / job), "520", str(tmp_path / "runs")]
    done = subprocess.run(["bash", *script], env=env, capture_output=True, text=True, timeout=300, cwd=REPO)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "--continue: would continue" in done.stdout
    standing = [line for line in done.stdout.splitlines() if "its config matches" in line]
    assert len(standing) == 2 and all("its state is here" in line or "finished" in line for line in standing)


def test_a_finished_sweep_packs_its_exports_without_the_states(tmp_path):
    """Twelve finished variants of 7.4 MB state (89 MB, more than a call brings back): their portable
    states stay behind, so the pack is one small part with every export, and nothing is refused."""
    out = _sweep_call(tmp_path, tmp_path / "m1", tmp_path / "packs", variants=12, state_mb=7.4, done=2)
    assert "(12 finished variant(s) packed without their portable state)" in out
    assert "over what a device call brings back" not in out
    (part,) = (tmp_path / "packs").glob("sweep_trot_pace_canter_pronk.tgz.part*")
    assert part.stat().st_size < 1048576
    names = packed_names(part)
    stamp = "sweeps/trot_pace_canter_pronk/2026-12-21_00-00-00"
    assert {f"{stamp}/v{k}/policy/policy.json" for k in range(12)} | {f"{stamp}/sweep.md"} <= names
    assert not any(n.endswith("portable.npz") or "/checkpoints" in n for n in names)


def test_an_evaluation_past_the_limit_is_stopped_and_the_sweep_still_packs(tmp_path):
    """experiments.sweep gets LIMIT_S + GRACE_S, then TERM: what it wrote is packed, since a device call
    killed before the pack would bring nothing back."""
    started = time.perf_counter()
    out = _sweep_call(
        tmp_path, tmp_path / "m1", tmp_path / "packs", 2, 0.1, limit=1, GRACE_S="1", FAKE_EVALUATION_S="60"
    )
    assert time.perf_counter() - started < 30
    log = (tmp_path / "packs" / "sweep_trot_pace_canter_pronk.log").read_text()
    assert "trained" in log and "evaluated" not in log
    assert "sweep.sh: experiments.sweep stopped at LIMIT_S + GRACE_S = 2 s (status 124)" in log
    assert "experiments.sweep exited 124" in out and "packed sweeps/trot_pace_canter_pronk/" in out
    (part,) = (tmp_path / "packs").glob("sweep_trot_pace_canter_pronk.tgz.part*")
    assert "sweeps/trot_pace_canter_pronk/2026-12-21_00-00-00/v1/portable.npz" in packed_names(part)


# The sweep job scripts (lateral_screening.sh, lateral_lead_check.sh, lateral_full_budget.sh, ...): a mistake
# in one (a misspelt key, values that do not line up) costs a scarce GPU call, so each runs with sweep.sh
# replaced by one that records its arguments, and those go through experiments.sweep --dry-run, which
# builds every variant's config without training.
RECORDER = '#!/usr/bin/env bash\nprintf "%s\\0" "$@" > "$RECORD"\n'


def sweep_of(script: str, tmp_path: Path, *args: str, **env: str) -> list:
    """The variants that ``experiments/jobs/SCRIPT LIMIT RUNS ARGS...`` would hand experiments.sweep."""
    shutil.copy(JOBS / script, tmp_path / script)
    (tmp_path / "sweep.sh").write_text(RECORDER)
    (tmp_path / "sweep.sh").chmod(0o755)
    record = tmp_path / "args"
    run_env = {**os.environ, "RECORD": str(record), **env}
    subprocess.run(["bash", str(tmp_path / script), "470", "runs", *args], check=True, env=run_env)
    limit, runs, name, *options = record.read_text().split("\0")[:-1]
    assert (limit, runs) == ("470", "runs")
    return sweep.main([name, *options, "--dry-run"])["variants"]


def test_every_job_script_stops_on_an_unset_variable():
    """Each runnable script (a shebang; compile_cache.sh is sourced) sets -u before its first command, so a
    misspelt variable costs an error, not a GPU call run with an empty value."""
    scripts = [p for p in sorted(JOBS.glob("*.sh")) if p.read_text().startswith("#!")]
    assert len(scripts) >= 16
    for script in scripts:
        code = [line for line in script.read_text().splitlines() if line and not line.startswith("#")]
        assert code[0] in ("set -u", "set -eu"), f"{script.name}: first command {code[0]!r}"


def test_the_lateral_screening_builds_its_eight_variants(tmp_path):
    variants = sweep_of("lateral_screening.sh", tmp_path, "--num-envs", "1536", CURRICULUM="600")
    cfgs = [v["config"] for v in variants]
    assert len(cfgs) == 8 and {c.num_envs for c in cfgs} == {1536}  # the later --num-envs wins
    assert {c.iterations for c in cfgs} == {600}
    paper, task_only = cfgs[0], cfgs[1]
    assert paper.env.command.curriculum_iterations == 600 and paper.env.guidance.enabled
    assert task_only.learner.ppo.group_weights == (0.0, 1.0) and not task_only.env.guidance.enabled
    assert task_only.env.command.curriculum_iterations == 1 and not task_only.env.physics_reward.enabled
    assert [c.env.guidance.decay_base for c in cfgs[:4]] == [0.998, 0.998, 0.99, 0.995]
    assert cfgs[4].env.sigmas.joint_imitation == 0.04 and cfgs[4].env.sigmas.feet_imitation == 0.04
    assert cfgs[5].env.imitation_command_gate == 1 and cfgs[6].env.sigmas.lin_vel_tracking == 1.0
    assert cfgs[7].learner.ppo.mirror_coef == 0.1
    # The style variants keep the paper's learner, but for the mirror loss's one coefficient.
    assert all(c.learner == paper.learner for c in cfgs[2:7])
    assert cfgs[7].learner == dataclasses.replace(
        paper.learner, ppo=dataclasses.replace(paper.learner.ppo, mirror_coef=0.1)
    )
    assert all(c.env.guidance.enabled and c.env.physics_reward.enabled for c in cfgs[2:])


def test_the_screening_keeps_the_papers_curriculum_by_default(tmp_path):
    cfgs = [v["config"] for v in sweep_of("lateral_screening.sh", tmp_path)]
    assert {(c.num_envs, c.iterations) for c in cfgs} == {(2048, 600)}
    assert [c.env.command.curriculum_iterations for c in cfgs] == [2000, 1] + [2000] * 6


def test_the_lead_check_repeats_the_decay_run_beside_its_controls(tmp_path):
    cfgs = [v["config"] for v in sweep_of("lateral_lead_check.sh", tmp_path)]
    assert len(cfgs) == 4 and {(c.num_envs, c.iterations) for c in cfgs} == {(4096, 600)}
    assert {c.env.command.curriculum_iterations for c in cfgs} == {2000}  # the lead's I_c, the paper's
    assert [c.env.guidance.decay_base for c in cfgs[:3]] == [0.998, 0.99, 0.995]
    task_only = cfgs[3]
    assert task_only.learner.ppo.group_weights == (0.0, 1.0)
    assert not task_only.env.guidance.enabled and not task_only.env.physics_reward.enabled


def test_the_full_budget_check_changes_one_thing_each_from_the_decay_099_run(tmp_path):
    variants = sweep_of("lateral_full_budget.sh", tmp_path)
    cfgs = [v["config"] for v in variants]
    assert {c.env.guidance.decay_base for c in cfgs} == {0.99} and {c.seed for c in cfgs} == {0}
    assert [c.env.sigmas.lin_vel_tracking_wide for c in cfgs] == [1.0, 0.0]  # two-scale task kernel
    assert [c.env.guidance.decay_floor for c in cfgs] == [0.0, 0.3]  # the prior's floor
    assert {(c.num_envs, c.iterations, c.env.command.curriculum_iterations) for c in cfgs} == {
        (4096, 2400, 2000)
    }
    assert all(c.env.guidance.enabled and c.learner.ppo.group_weights == (0.5, 0.5) for c in cfgs)
    assert {c.policy_history_every for c in cfgs} == {400}  # what it keeps, not what it trains
    assert {c.checkpoint_every for c in cfgs} == {200}  # the same: half the saves a call pays for
    # Against the decay-0.99 run (the full method with that one override), each differs in one field.
    base = configs.requested("paper_literal", ["env.guidance.decay_base=0.99"], num_envs=4096)
    for cfg, changed in zip(cfgs, ("sigmas", "guidance"), strict=True):
        assert cfg.learner == base.learner
        assert [
            f.name
            for f in dataclasses.fields(cfg.env)
            if getattr(cfg.env, f.name) != getattr(base.env, f.name)
        ] == [changed]


def test_the_floor_pair_changes_one_thing_each_from_the_pairs_floor_run(tmp_path):
    """lateral_floor_pair.sh: the full-budget pair's v1 (decay 0.99, floor 0.3) with the guidance's command
    gate, and with DOCE's expansion gated per clip at 0.6, otherwise the pair's settings; each differs from
    v1 in one field."""
    cfgs = [v["config"] for v in sweep_of("lateral_floor_pair.sh", tmp_path)]
    got = [(c.env.guidance.command_gate, c.env.command.expansion_gate) for c in cfgs]
    assert got == [(1.0, 0.0), (0.0, 0.6)]
    assert {(c.env.guidance.decay_base, c.env.guidance.decay_floor, c.seed) for c in cfgs} == {(0.99, 0.3, 0)}
    assert {(c.policy_history_every, c.checkpoint_every) for c in cfgs} == {(400, 200)}
    assert {(c.num_envs, c.iterations, c.env.command.curriculum_iterations) for c in cfgs} == {
        (4096, 2400, 2000)
    }
    assert {c.env.sigmas.lin_vel_tracking_wide for c in cfgs} == {0.0}
    floor = ["env.guidance.decay_base=0.99", "env.guidance.decay_floor=0.3"]
    base = configs.requested("paper_literal", floor, num_envs=4096)
    for cfg, changed in zip(cfgs, ("guidance", "command"), strict=True):
        assert cfg.learner == base.learner
        fields = dataclasses.fields(cfg.env)
        assert [f.name for f in fields if getattr(cfg.env, f.name) != getattr(base.env, f.name)] == [changed]


def test_the_cadence_pair_changes_one_thing_each_from_both_gates(tmp_path):
    """lateral_cadence_pair.sh: lateral_gate_arm.sh's ARM=both run (decay 0.99, floor 0.3, both gates, seed
    0) with the command gate at 0.5, and with the floor at 0.5; each differs from that run in one field."""
    cfgs = [v["config"] for v in sweep_of("lateral_cadence_pair.sh", tmp_path)]
    got = [(c.env.guidance.command_gate, c.env.guidance.decay_floor) for c in cfgs]
    assert got == [(0.5, 0.3), (1.0, 0.5)]
    assert {(c.seed, c.policy_history_every, c.checkpoint_every) for c in cfgs} == {(0, 400, 200)}
    both_gates = [
        "env.guidance.decay_base=0.99",
        "env.guidance.decay_floor=0.3",
        "env.command.expansion_gate=0.6",
        "env.guidance.command_gate=1.0",
    ]
    base = configs.requested("paper_literal", both_gates, num_envs=4096)
    for cfg, changed in zip(cfgs, ("env.guidance.command_gate", "env.guidance.decay_floor"), strict=True):
        assert (cfg.num_envs, cfg.iterations) == (base.num_envs, base.iterations) == (4096, 2400)
        differ = {d[0] for d in configs.config_differences(cfg, base)}
        assert differ - {"name", "policy_history_every", "checkpoint_every"} == {changed}


def test_the_clock_pair_adds_the_clock_to_both_command_gate_settings(tmp_path):
    """lateral_clock_pair.sh: both gates (floor 0.3) and the cadence pair's v1 (floor 0.5), each with the
    actor's clip clock; each differs from its clockless run in the clock alone."""
    cfgs = [v["config"] for v in sweep_of("lateral_clock_pair.sh", tmp_path)]
    assert [c.env.guidance.decay_floor for c in cfgs] == [0.3, 0.5]
    assert all(c.env.actor_clip_clock for c in cfgs)
    assert {c.env.imitation_command_gate for c in cfgs} == {0.0}  # what ran, whatever the default becomes
    assert {(c.seed, c.policy_history_every, c.checkpoint_every) for c in cfgs} == {(0, 400, 200)}
    for cfg in cfgs:
        clockless = configs.requested(
            "paper_literal",
            [
                "env.guidance.decay_base=0.99",
                f"env.guidance.decay_floor={cfg.env.guidance.decay_floor}",
                "env.command.expansion_gate=0.6",
                "env.guidance.command_gate=1.0",
            ],
            num_envs=4096,
        )
        assert (cfg.num_envs, cfg.iterations) == (clockless.num_envs, clockless.iterations) == (4096, 2400)
        differ = {d[0] for d in configs.config_differences(cfg, clockless)}
        assert differ - {"name", "policy_history_every", "checkpoint_every"} == {"env.actor_clip_clock"}


def test_the_imitation_gate_pair_gates_the_clock_pairs_v1_imitation_terms(tmp_path):
    """lateral_imitation_gate_pair.sh: the clock pair's v1 (floor 0.5) with the imitation terms weighted by
    command compatibility at k = 0.5 and 1; each differs from v1 in that one key."""
    cfgs = [v["config"] for v in sweep_of("lateral_imitation_gate_pair.sh", tmp_path)]
    assert [c.env.imitation_command_gate for c in cfgs] == [0.5, 1.0]
    clock_v1 = [v["config"] for v in sweep_of("lateral_clock_pair.sh", tmp_path)][1]
    assert clock_v1.env.guidance.decay_floor == 0.5
    for cfg in cfgs:
        assert (cfg.seed, cfg.num_envs, cfg.iterations) == (
            clock_v1.seed,
            clock_v1.num_envs,
            clock_v1.iterations,
        )
        differ = {d[0] for d in configs.config_differences(cfg, clock_v1)}
        assert differ - {"name"} == {"env.imitation_command_gate"}


def test_the_imitation_gate_seeds_repeat_the_pairs_v0_on_seeds_1_and_2(tmp_path):
    """lateral_imitation_gate_seeds.sh: the imitation-gate pair's v0 (k = 0.5) on seeds 1 and 2; each
    differs from v0 in the seed alone."""
    cfgs = [v["config"] for v in sweep_of("lateral_imitation_gate_seeds.sh", tmp_path)]
    v0 = next(v["config"] for v in sweep_of("lateral_imitation_gate_pair.sh", tmp_path))
    assert v0.env.imitation_command_gate == 0.5 and v0.seed == 0
    assert [c.seed for c in cfgs] == [1, 2]
    for cfg in cfgs:
        assert (cfg.num_envs, cfg.iterations) == (v0.num_envs, v0.iterations) == (4096, 2400)
        differ = {d[0] for d in configs.config_differences(cfg, v0)}
        assert differ - {"name"} == {"seed"}


def test_the_reflection_pair_takes_one_of_c_and_ds_two_differences_each(tmp_path):
    """ablation_reflection_pair.sh: v0 is D (trot_pace_canter_pronk) without the reflected conditions, v1
    is C (ablation_c) with them; each differs from its base in the condition mask alone."""
    cfgs = [v["config"] for v in sweep_of("ablation_reflection_pair.sh", tmp_path)]
    assert [c.env.episode.condition_mask for c in cfgs] == [(1.0, 1.0, 0.0, 0.0), (1.0, 1.0, 1.0, 1.0)]
    assert {(c.num_envs, c.iterations, c.checkpoint_every, c.seed) for c in cfgs} == {(4096, 2400, 1000, 0)}
    for cfg, base in zip(cfgs, ("trot_pace_canter_pronk", "ablation_c"), strict=True):
        differ = {d[0] for d in configs.config_differences(cfg, configs.requested(base, num_envs=4096))}
        assert differ - {"name", "checkpoint_every"} == {"env.episode.condition_mask"}, base


def test_the_reference_lead_run_hands_the_queue_its_experiment_and_one_save_a_call(tmp_path):
    """reference_lead_run.sh: gpu_queue.sh trains trot_pace_canter_pronk_reference_lead alone, no tracking
    policies and no evaluation on the device, checkpoint_every 1000 before the caller's TRAIN_ARGS."""
    shutil.copy(JOBS / "reference_lead_run.sh", tmp_path / "reference_lead_run.sh")
    record = tmp_path / "record"
    (tmp_path / "gpu_queue.sh").write_text(
        '#!/usr/bin/env bash\nprintf "%s|%s|%s|%s|%s\\n" "$*" "$EXPERIMENTS" "[$TRACKING]" "[$PROTOCOLS]" '
        f'"$TRAIN_ARGS" > {record}\n'
    )
    (tmp_path / "gpu_queue.sh").chmod(0o755)
    env = {**os.environ, "TRAIN_ARGS": "--iterations 2"}
    subprocess.run(["bash", str(tmp_path / "reference_lead_run.sh"), "540", "runs"], check=True, env=env)
    assert record.read_text().strip() == (
        "540 runs|trot_pace_canter_pronk_reference_lead|[]|[]|--set checkpoint_every=1000 --iterations 2"
    )
    cfg = configs.requested("trot_pace_canter_pronk_reference_lead", ["checkpoint_every=1000"])
    differ = {d[0] for d in configs.config_differences(cfg, configs.get("trot_pace_canter_pronk"))}
    assert differ - {"name", "checkpoint_every"} == {"env.actor_reference_lead"}


def test_a_dry_run_writes_nothing_and_refuses_what_the_sweep_would(tmp_path):
    vary = ["--vary", "env.guidance.decay_base=0.99,0.995", "--runs-dir", str(tmp_path), "--dry-run"]
    listed = sweep.main(["trot_pace_canter_pronk", *vary])["variants"]
    assert [v["label"] for v in listed] == ["v0_base", "v1_decay_base-0.995"]  # the full method's is 0.99
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(SystemExit, match="unknown key"):
        sweep.main(["trot_pace_canter_pronk", "--vary", "env.no_such_key=1,2", "--dry-run"])


def test_the_device_wheels_lose_only_their_test_data_and_still_install(tmp_path):
    """``slim_wheels.py`` on a small stand-in of MJX's wheel: the test models go, from the archive and its
    RECORD; the code stays byte for byte; pip installs the result; a second pass changes nothing."""
    sys.path.insert(0, str(JOBS))
    try:
        import slim_wheels
    finally:
        sys.path.remove(str(JOBS))
    wheel = tmp_path / "mujoco_mjx-3.17.0-py3-none-any.whl"
    files = {
        "mujoco/mjx/__init__.py": b"VALUE = 1\n",
        "mujoco/mjx/_src/io.py": b"def put_model():\n    return 0\n",
        "mujoco/mjx/test_data/humanoid.xml": b"<mujoco/>" * 5000,
        "mujoco_mjx-3.17.0.dist-info/METADATA": b"Metadata-Version: 2.1\nName: mujoco-mjx\nVersion: 3.17.0\n",
        "mujoco_mjx-3.17.0.dist-info/WHEEL": b"Wheel-Version: 1.0\nRoot-Is-Purelib: true\n"
        b"Tag: py3-none-any\n",
    }
    record = "".join(f"{name},,\n" for name in files) + "mujoco_mjx-3.17.0.dist-info/RECORD,,\n"
    with zipfile.ZipFile(wheel, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in files.items():
            z.writestr(name, data)
        z.writestr("mujoco_mjx-3.17.0.dist-info/RECORD", record)
    assert slim_wheels.slim_wheel(wheel) > 0
    with zipfile.ZipFile(wheel) as z:
        names = z.namelist()
        assert not [n for n in names if "test_data" in n]
        assert "test_data" not in z.read("mujoco_mjx-3.17.0.dist-info/RECORD").decode()
        assert z.read("mujoco/mjx/_src/io.py") == files["mujoco/mjx/_src/io.py"]
    assert slim_wheels.slim_wheel(wheel) == 0  # nothing left to strip: untouched
    target = tmp_path / "site"
    pip = [sys.executable, "-m", "pip", "install", "-q", "--no-index", "--no-deps", "--no-compile"]
    subprocess.run([*pip, "--target", str(target), str(wheel)], check=True)
    assert (target / "mujoco" / "mjx" / "_src" / "io.py").is_file()
    assert not (target / "mujoco" / "mjx" / "test_data").exists()
    with pytest.raises(SystemExit, match="no wheels in"):
        slim_wheels.main([str(tmp_path / "empty")])


def test_a_sweep_pack_unpacks_flat_into_a_new_folder(tmp_path):
    """``experiments.runs unpack-sweep DEST PART...``: the pack sweep.sh splits (parts in order) becomes
    DEST/sweep.json and DEST/VARIANT/..., the metrics gzipped and the grid's chunks left out; an existing
    DEST, a missing part and parts out of order are refused by name, and nothing is written then."""
    from experiments import runs as runs_cli

    stamp = tmp_path / "runs" / "sweeps" / "trot_pace_canter_pronk" / "2026-12-21_18-43-02"
    files = {
        "sweep.json": b'{"variants": []}',
        "sweep.md": b"# Sweep\n",
        "v0_base/config.json": b"{}",
        "v0_base/metrics.jsonl": b'{"iteration": 1.0}\n' * 500,
        "v0_base/policy/policy.json": b"{}",
        "v0_base/evaluation/results.json": b"{}",
        "v0_base/evaluation/chunks/grid9_9x9x9_1602/grid9_0000_0_2916.npy": b"\0" * 100,
        "v1_decay_base-0.99/portable.npz": b"state",  # an unfinished variant keeps its state
    }
    for name, data in files.items():
        (stamp / name).parent.mkdir(parents=True, exist_ok=True)
        (stamp / name).write_bytes(data)
    pack = tmp_path / "pack.tgz"
    with tarfile.open(pack, "w:gz") as tar:
        tar.add(stamp, arcname=str(stamp.relative_to(tmp_path / "runs")))
    data = pack.read_bytes()
    parts = [tmp_path / "sweep.tgz.part00", tmp_path / "sweep.tgz.part01"]
    parts[0].write_bytes(data[: len(data) // 2])
    parts[1].write_bytes(data[len(data) // 2 :])
    dest = tmp_path / "artifacts" / "screening"
    assert runs_cli.main(["unpack-sweep", str(dest), *map(str, parts)]) == 0
    got = {str(p.relative_to(dest)) for p in dest.rglob("*") if p.is_file()}
    assert got == {
        "sweep.json",
        "sweep.md",
        "v0_base/config.json",
        "v0_base/metrics.jsonl.gz",
        "v0_base/policy/policy.json",
        "v0_base/evaluation/results.json",
        "v1_decay_base-0.99/portable.npz",
    }
    metrics = gzip.decompress((dest / "v0_base" / "metrics.jsonl.gz").read_bytes())
    assert metrics == files["v0_base/metrics.jsonl"]
    with pytest.raises(SystemExit, match="exists"):
        runs_cli.main(["unpack-sweep", str(dest), *map(str, parts)])
    with pytest.raises(SystemExit, match="no such part"):
        runs_cli.main(["unpack-sweep", str(tmp_path / "other"), str(tmp_path / "sweep.tgz.part02")])
    with pytest.raises(SystemExit, match="not a gzipped tar in order"):
        runs_cli.main(["unpack-sweep", str(tmp_path / "other"), *map(str, reversed(parts))])
    assert not (tmp_path / "other").exists() and [p.name for p in dest.parent.iterdir()] == ["screening"]


def test_a_finished_run_is_collected_with_its_own_log_lines(tmp_path):
    """``experiments.runs collect RUN DEST --log LOG``: config, sessions, the export, the metrics gzipped
    and the group's log gzipped without the other stacked runs' progress lines; an unfinished run, a
    missing file and an existing DEST are refused by name, and nothing is written then."""
    from experiments import runs as runs_cli

    run = tmp_path / "runs" / "data_r1" / "2026-12-25_09-29-08"
    files = {
        "config.json": json.dumps({"name": "data_r1", "iterations": 4}),
        "sessions.jsonl": '{"start": 0}\n',
        "metrics.jsonl": '{"iteration": 1.0}\n' * 4,
        "policy/policy.json": json.dumps({"iteration": 4}),
        "policy/policy.npz": "weights",
        "portable.npz": "state",  # the trainer's state: not needed once the run has finished
    }
    for name, data in files.items():
        (run / name).parent.mkdir(parents=True, exist_ok=True)
        (run / name).write_text(data)
    log = tmp_path / "runs" / "logs" / "data_r1+data_r2.log"
    log.parent.mkdir(parents=True)
    log.write_text(
        "data_r1, data_r2: 4096 envs each\n"
        "data_r1 it     4/4 | style 0.1\n"
        "data_r2 it     4/4 | style 0.2\n"
        "time limit 475 s: checkpoint at 4, stopping\n"
    )
    dest = tmp_path / "artifacts" / "data_r1"
    assert runs_cli.main(["collect", str(run), str(dest), "--log", str(log)]) == 0
    got = {str(p.relative_to(dest)) for p in dest.rglob("*") if p.is_file()}
    expected = {"config.json", "sessions.jsonl", "policy/policy.json", "policy/policy.npz"}
    assert got == expected | {"metrics.jsonl.gz", "train.log.gz"}
    assert gzip.decompress((dest / "metrics.jsonl.gz").read_bytes()).decode() == files["metrics.jsonl"]
    assert gzip.decompress((dest / "train.log.gz").read_bytes()).decode() == (
        "data_r1, data_r2: 4096 envs each\n"
        "data_r1 it     4/4 | style 0.1\n"
        "time limit 475 s: checkpoint at 4, stopping\n"
    )
    assert (dest / "policy" / "policy.npz").read_text() == "weights"
    with pytest.raises(SystemExit, match="exists"):
        runs_cli.main(["collect", str(run), str(dest)])
    (run / "policy" / "policy.json").write_text(json.dumps({"iteration": 3}))
    with pytest.raises(SystemExit, match="iteration 3 of the 4"):
        runs_cli.main(["collect", str(run), str(tmp_path / "other")])
    (run / "sessions.jsonl").unlink()
    with pytest.raises(SystemExit, match=r"missing sessions\.jsonl"):
        runs_cli.main(["collect", str(run), str(tmp_path / "other")])
    assert [p.name for p in dest.parent.iterdir()] == ["data_r1"]


# A stand-in interpreter for cpu_results.sh: experiments.runs is the real one; experiments.evaluate adds
# its protocol to OUT/results.json (and a grid chunk), experiments.learning_report writes its report.
FAKE_RESULTS_PYTHON = f"""#!{sys.executable}
import json, os, sys
from pathlib import Path

{FAKE_RUNS_MODULE}
if args[0] == "-c":  # has(): run the snippet as python -c would, with its own arguments
    sys.argv = ["-c", *args[2:]]
    exec(args[1])
module, rest = args[1], args[2:]
with open(os.environ["FAKE_CALLS"], "a") as calls:
    calls.write(" ".join(args[1:]) + "\\n")
if module == "experiments.evaluate":
    out = Path(rest[rest.index("--out") + 1])
    (out / "chunks").mkdir(parents=True, exist_ok=True)
    if os.environ.get("FAKE_FAIL") == rest[rest.index("--protocols") + 1]:
        sys.exit("stopped")  # before its results, as a stopped evaluation
    results = json.loads((out / "results.json").read_text()) if (out / "results.json").is_file() else {{}}
    results[rest[rest.index("--protocols") + 1]] = {{"mean": 0.2}}
    (out / "results.json").write_text(json.dumps(results))
elif module == "experiments.learning_report":
    (Path(rest[0]) / "learning_report.json").write_text("{{}}")
"""


def test_cpu_results_collects_evaluates_and_reports_each_finished_run_and_continues_a_stopped_one(tmp_path):
    """``cpu_results.sh RUNS NAME...`` on an unpacked stacked group: each run is collected into DEST/NAME
    with its group's log, evaluated (reference, then grid9 in one chunk, then qualitative), reported, and
    its grid chunks dropped; a call stopped in grid9 continues there (no second collect or reference); an
    unfinished run is refused by name."""
    fake = tmp_path / "python"
    fake.write_text(FAKE_RESULTS_PYTHON)
    fake.chmod(0o755)
    runs, dest, calls = tmp_path / "runs", tmp_path / "artifacts", tmp_path / "calls.log"
    for name, done in (("data_r1", 4), ("ablation_c", 4), ("amp_baseline", 2)):
        run = runs / name / "2026-12-25_09-29-08"
        (run / "policy").mkdir(parents=True)
        (run / "config.json").write_text(json.dumps({"name": name, "iterations": 4}))
        (run / "policy" / "policy.json").write_text(json.dumps({"iteration": done}))
        for file in ("sessions.jsonl", "metrics.jsonl", "policy/policy.npz"):
            (run / file).write_text("x\n")
    (runs / "logs").mkdir()
    (runs / "logs" / "data_r1+ablation_c.log").write_text("data_r1 it 4/4\nablation_c it 4/4\n")
    (runs / "logs" / "ablation_c_extra.log").write_text("not this group's\n")
    env = dict(os.environ, PYTHON=str(fake), PYTHONPATH=str(REPO), DEST=str(dest), FAKE_CALLS=str(calls))

    def results(*names, **extra):
        return subprocess.run(
            ["bash", str(JOBS / "cpu_results.sh"), str(runs), *names],
            env=env | extra,
            capture_output=True,
            text=True,
            timeout=120,
        )

    stopped = results("data_r1", "ablation_c", FAKE_FAIL="grid9")
    assert stopped.returncode != 0 and not (dest / "ablation_c").exists()
    done = results("data_r1", "ablation_c")
    assert done.returncode == 0, done.stdout + done.stderr
    for name in ("data_r1", "ablation_c"):
        assert json.loads((dest / name / "evaluation" / "results.json").read_text()).keys() == {
            "reference",
            "grid9",
            "qualitative",
        }
        assert (dest / name / "learning_report.json").is_file()
        assert not (dest / name / "evaluation" / "chunks").exists()
        log = gzip.decompress((dest / name / "train.log.gz").read_bytes()).decode()
        assert log == f"{name} it 4/4\n"
    lines = calls.read_text().splitlines()
    evaluations = [line.split()[1:] for line in lines if line.startswith("experiments.evaluate")]
    policy_r1, policy_c = str(dest / "data_r1" / "policy"), str(dest / "ablation_c" / "policy")
    assert [(e[0], e[2]) for e in evaluations] == [
        (policy_r1, "reference"),
        (policy_r1, "grid9"),  # stopped here
        (policy_r1, "grid9"),
        (policy_r1, "qualitative"),
        (policy_c, "reference"),
        (policy_c, "grid9"),
        (policy_c, "qualitative"),
    ]
    assert all("--chunk" in e for e in evaluations if e[2] == "grid9")
    assert sum(line.startswith("experiments.learning_report") for line in lines) == 2
    unfinished = results("amp_baseline")
    assert unfinished.returncode != 0 and "iteration 2 of the 4" in unfinished.stderr
    assert not (dest / "amp_baseline").exists()


def _aside_checkout(tmp_path):
    """A checkout with aside.sh and one artifact; the function that runs ``aside.sh VERB`` in it."""
    (tmp_path / "experiments" / "jobs").mkdir(parents=True)
    script = tmp_path / "experiments" / "jobs" / "aside.sh"
    shutil.copy(JOBS / "aside.sh", script)
    (tmp_path / "artifacts" / "run").mkdir(parents=True)
    (tmp_path / "artifacts" / "run" / "policy.npz").write_bytes(b"\x00weights")

    def aside(verb, **env):
        run_env = {**os.environ, **env}
        return subprocess.run(["bash", str(script), verb], capture_output=True, text=True, env=run_env)

    return aside


def test_artifacts_go_aside_for_a_device_call_and_come_back_whole(tmp_path):
    """aside.sh moves artifacts/ into the ignored .aside/ and back, byte for byte, and refuses to move
    it twice or to overwrite a restored one (the second copy would be lost)."""
    aside = _aside_checkout(tmp_path)
    assert aside("out").returncode == 0
    assert not (tmp_path / "artifacts").exists()
    assert (tmp_path / ".aside" / "artifacts" / "run" / "policy.npz").read_bytes() == b"\x00weights"
    twice = aside("out")
    assert twice.returncode == 1 and "already aside" in twice.stderr
    assert aside("back").returncode == 0
    assert (tmp_path / "artifacts" / "run" / "policy.npz").read_bytes() == b"\x00weights"
    assert not (tmp_path / ".aside").exists()
    (tmp_path / ".aside" / "artifacts").mkdir(parents=True)
    clash = aside("back")
    assert clash.returncode == 1 and "artifacts/ exists" in clash.stderr
    assert (tmp_path / "artifacts" / "run" / "policy.npz").exists()
    assert aside("sideways").returncode == 2


def test_artifacts_stay_while_a_job_of_the_checkout_names_them(tmp_path):
    """A process working in the checkout with artifacts/ on its command line (followup.sh, evaluate) keeps
    aside.sh from moving the folder away under it, named by its pid; ASIDE_FORCE=1 moves it anyway."""
    aside = _aside_checkout(tmp_path)
    job = subprocess.Popen(["bash", "-c", "sleep 60; : artifacts/run"], cwd=tmp_path)
    try:
        refused = aside("out")
        assert refused.returncode == 1 and str(job.pid) in refused.stderr
        assert (tmp_path / "artifacts" / "run" / "policy.npz").is_file()
        assert aside("out", ASIDE_FORCE="1").returncode == 0
        assert aside("back").returncode == 0
    finally:
        job.kill()
        job.wait()
    assert aside("out").returncode == 0 and not (tmp_path / "artifacts").exists()
    # a second artifacts/ made while the first is aside does not go over it
    (tmp_path / "artifacts").mkdir()
    over = aside("out")
    assert over.returncode == 1 and ".aside/artifacts exists" in over.stderr
    assert (tmp_path / ".aside" / "artifacts" / "run" / "policy.npz").read_bytes() == b"\x00weights"


# Stands in for python3 in sweep_fine.sh: -m experiments.runs is the real module; -m experiments.evaluate
# RUN --protocols fine --out DIR merges a fine entry into DIR/results.json (as the real one keeps what it
# finds there) and writes a chunk and the fine grid's plots, after FAKE_EVALUATION_S seconds if set.
FAKE_FINE_PYTHON = f"""#!{sys.executable}
import json, os, sys, time
from pathlib import Path

{FAKE_RUNS_MODULE}
assert args[1] == "experiments.evaluate" and args[3:6] == ["--protocols", "fine", "--out"], args
out = Path(args[6])
(out / "chunks" / "fine").mkdir(parents=True, exist_ok=True)
(out / "chunks" / "fine" / "0000.npy").write_bytes(b"chunk")
time.sleep(float(os.environ.get("FAKE_EVALUATION_S", "0")))
results = json.loads((out / "results.json").read_text()) if (out / "results.json").is_file() else {{}}
results["fine"] = {{"all_gaits_agreement": [90.0, 86.0, 80.0], "run": Path(args[2]).name}}
(out / "results.json").write_text(json.dumps(results))
(out / "marginals.png").write_bytes(b"png")
"""


def _fine_call(tmp_path, runs, *variant, limit=60, **extra_env):
    fake = tmp_path / "python"
    fake.write_text(FAKE_FINE_PYTHON)
    fake.chmod(0o755)
    env = dict(os.environ, PYTHON=str(fake), PYTHONPATH=str(REPO), OUT=str(tmp_path / "out"), **extra_env)
    script = [str(JOBS / "sweep_fine.sh"), str(limit), str(runs), "trot_pace_canter_pronk", *variant]
    return subprocess.run(["bash", *script], env=env, capture_output=True, text=True, timeout=120)


def _scored_sweep(runs: Path, scores: dict) -> Path:
    """A sweep folder whose variants hold the given Grid-9^3 means (None: not evaluated)."""
    sweep_dir = runs / "sweeps" / "trot_pace_canter_pronk" / "2026-12-24_00-00-00"
    for label, mean in scores.items():
        (sweep_dir / label / "evaluation").mkdir(parents=True)
        (sweep_dir / label / "config.json").write_text("{}")
        if mean is not None:
            results = {"grid9": {"mean": mean, "per_gait": {}}}
            (sweep_dir / label / "evaluation" / "results.json").write_text(json.dumps(results))
    return sweep_dir


def test_the_best_variant_is_the_lowest_grid9_of_those_scored(tmp_path):
    """``experiments.runs best``: the lowest grid9.mean wins, a variant without the score is no candidate,
    a tie goes to the first name; a sweep with no score is refused, naming the file and field."""
    from experiments import runs as runs_cli

    sweep_dir = _scored_sweep(tmp_path, {"v0_a": 0.31, "v1_b": 0.27, "v2_c": None, "v3_d": 0.27})
    assert runs_cli.best_variant(sweep_dir) == sweep_dir / "v1_b"
    empty = _scored_sweep(tmp_path / "other", {"v0_a": None})
    with pytest.raises(SystemExit, match=r"results.json, field grid9.mean"):
        runs_cli.best_variant(empty)


def test_the_fine_grid_runs_on_the_best_variant_and_comes_back_as_one_file(tmp_path):
    """sweep_fine.sh evaluates the variant with the lowest Grid-9^3 (or the one named) and packs its
    evaluation/ without the chunks into OUT/fine_VARIANT.tgz, the grid9 entry kept beside the fine one;
    stopped at LIMIT_S it still packs and says how to continue; no sweep, no scored variant and an
    unknown variant are refused."""
    runs = tmp_path / "runs"
    sweep_dir = _scored_sweep(runs, {"v0_wide": 0.27, "v1_floor": 0.25})
    done = _fine_call(tmp_path, runs)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "fine grid for v1_floor" in done.stdout
    pack = tmp_path / "out" / "fine_v1_floor.tgz"
    assert packed_names(pack) == {"evaluation", "evaluation/results.json", "evaluation/marginals.png"}
    with tarfile.open(pack) as tar:
        results = json.loads(tar.extractfile("evaluation/results.json").read())
    assert results["grid9"]["mean"] == 0.25 and results["fine"]["run"] == "v1_floor"

    named = _fine_call(tmp_path, runs, "v0_wide")
    assert named.returncode == 0 and (tmp_path / "out" / "fine_v0_wide.tgz").is_file()

    stopped = _fine_call(tmp_path, runs, "v0_wide", limit=1, FAKE_EVALUATION_S="30")
    assert stopped.returncode == 124 and "the same command on this machine continues" in stopped.stdout
    assert (sweep_dir / "v0_wide" / "evaluation" / "chunks" / "fine" / "0000.npy").is_file()

    assert "no such variant" in _fine_call(tmp_path, runs, "v9_none").stderr
    assert "no sweep of trot_pace_canter_pronk" in _fine_call(tmp_path, tmp_path / "nothing").stderr
    _scored_sweep(tmp_path / "unscored", {"v0_a": None})
    refused = _fine_call(tmp_path, tmp_path / "unscored")
    assert refused.returncode != 0 and "holds a Grid-9^3 score" in refused.stderr


def test_followup_runs_every_probe_from_the_root_on_relative_paths(tmp_path):
    """artifacts/diagnostics/lateral/followup.sh with a recording interpreter: the protocols a run lacks
    are evaluated, and the reference protocol of its iteration-2,000 export; every probe (the phase probe
    too) and each kept export's probes run from the repository root, and no call names the run by an
    absolute path (so the files it writes name none)."""
    run = REPO / "runs" / f"followup_test_{os.getpid()}"
    (run / "evaluation").mkdir(parents=True)
    for kept in ("iteration_00400", "iteration_02000"):
        (run / "policy_history" / kept).mkdir(parents=True)
    try:
        (run / "config.json").write_text("{}")
        (run / "evaluation" / "results.json").write_text(json.dumps({"grid9": {}, "reference": {}}))
        calls = tmp_path / "calls"
        python = tmp_path / "python"
        python.write_text(
            '#!/usr/bin/env bash\n[ "$1" = - ] && { cat > /dev/null; echo qualitative; exit 0; }\n'
            'echo "$PWD $*" >> "$CALLS"\n'
        )
        python.chmod(0o755)
        env = {**os.environ, "PYTHON": str(python), "CALLS": str(calls), "FINE_SAMPLE": "0"}
        script = REPO / "artifacts" / "diagnostics" / "lateral" / "followup.sh"
        subprocess.run(["bash", str(script), str(run)], check=True, env=env, cwd=tmp_path)
        lines = calls.read_text().splitlines()
        rel = str(run.relative_to(REPO))
        assert all(line.split()[0] == str(REPO) for line in lines)
        assert not any(arg.startswith("/") for line in lines for arg in line.split()[1:])
        called = [line.split()[1] if line.split()[1] != "-m" else line.split()[2] for line in lines]
        probes = "artifacts/diagnostics/lateral/"
        assert called[0] == "experiments.evaluate" and lines[0].endswith(
            f"{rel} --protocols qualitative --out {rel}/evaluation"
        )
        for probe in ("phase_probe.py", "pronk_height_probe.py", "advantage_probe.py", "pair_rule.py"):
            assert probes + probe in called, probe
        early = f"{rel}/policy_history/iteration_02000"
        assert lines[1].endswith(f"{early} --protocols reference --out {rel}/evaluation_iteration_2000")
        assert f"{rel}/phase_probe.json {rel}" in " ".join(lines)
        assert f"{rel}/advantage_history/iteration_00400.json {rel}/policy_history/iteration_00400" in (
            " ".join(lines)
        )
        assert {"experiments.sim2sim", "experiments.learning_report"} <= set(called)
    finally:
        shutil.rmtree(run)
