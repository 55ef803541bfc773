"""Self-describing policy export: ``policy.npz`` (actor weights, observation normalizer, action std) and
``policy.json`` (everything needed to run the actor without this code).

``policy.json`` gives the observation layout (each term's name, size, scale, order and frame), gait codes,
command ranges, joint names and order, default pose, action scale, Kp / Kd, control and physics dt,
effort limits, the network structure and the training commit. The actor's input is

    o_norm = clip((o - obs_mean) / sqrt(obs_var + 1e-8), -5, 5)

with ``o`` the observation built as the layout says (49 entries; 52 where it lists ``base_lin_vel``, 2 more
where it lists ``clip_clock``, whose clock ``clock`` describes, 1 more where it lists ``reference_lead``,
s_r: +1 for the clips as recorded), and its output a [12] is turned into joint targets
q* = q_default + action_scale * a and torques Kp (q* - q) - Kd qdot, clipped to the effort limits.

Both files are written atomically (temporary file, then rename), the JSON last, so a directory with a
``policy.json`` always holds a complete export. :func:`read_export` refuses a missing or corrupt one with
a message naming the file and the field.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from omnimimic_jax.core import observation, provenance, robot
from omnimimic_jax.core.atomic import write_atomic
from omnimimic_jax.core.errors import InputError
from omnimimic_jax.core.observation import GAITS

FORMAT = "omnimimic-policy"
VERSION = 1
POLICY_NPZ = "policy.npz"
POLICY_JSON = "policy.json"
NORMALIZER_EPS = 1e-8
NORMALIZER_CLIP = 5.0


class ExportError(InputError):
    """A policy export that cannot be used; the message names the file and the field."""


def flatten_params(tree, prefix: str = "") -> dict[str, np.ndarray]:
    """Nested Flax params -> {"a/b/kernel": array} (keys sorted by the caller's iteration order)."""
    out = {}
    for name, value in tree.items():
        key = f"{prefix}{name}"
        if hasattr(value, "items"):  # dict or FrozenDict
            out.update(flatten_params(value, key + "/"))
        else:
            out[key] = np.asarray(value, dtype=np.float32)
    return out


def unflatten_params(flat: dict[str, np.ndarray]) -> dict:
    tree: dict = {}
    for key, value in flat.items():
        node = tree
        *parents, leaf = key.split("/")
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = value
    return tree


def network_description(actor: str, gamma_r: float, obs_size: int = observation.ACTOR_OBS_SIZE) -> dict:
    from omnimimic_jax.learn import networks

    common = {"activation": "elu", "output": "linear", "output_size": networks.ACTION_SIZE}
    if actor == "dense":
        widths = list(networks.DENSE_WIDTHS)
        return {"kind": "dense", "widths": widths, "param_prefix": "params/MLP_0", **common}
    return {
        "kind": "smp",
        "equation": "a = a_sh(o, z) + gamma_r * sum_k softmax(W z + b)_k * tanh(r_k(o))",
        "shared_widths": list(networks.SMP_SHARED_WIDTHS),
        "shared_input": "the whole observation (o, z)",
        "branch_widths": list(networks.SMP_BRANCH_WIDTHS),
        "branch_input": f"the observation without the gait code (first {obs_size - len(GAITS)} entries)",
        "branches": networks.SMP_BRANCHES,
        "gamma_r": gamma_r,
        "param_prefixes": {
            "shared": "params/shared",
            "branches": [f"params/residuals_{k}" for k in range(networks.SMP_BRANCHES)],
            "gate": "params/gate",
        },
        **common,
    }


def policy_description(
    experiment: dict, iteration: int, commit: str | None = None, stride_periods: dict | None = None
) -> dict:
    """The ``policy.json`` contents for an experiment config (as :func:`experiments.configs.to_dict`);
    an actor with the clip clock (``env.actor_clip_clock``) needs each gait's ``stride_periods`` (s,
    :func:`omnimimic_jax.env.reference.stride_periods`), the rate its deployed clock runs at."""
    env, learner = experiment["env"], experiment["learner"]
    clock = env.get("actor_clip_clock", False)
    terms = observation.actor_obs_terms(
        env.get("reference_observation", False),
        env.get("actor_base_lin_vel", False),
        clock,
        env.get("actor_reference_lead", False),
    )
    size = sum(t.size for t in terms)
    extra = {}
    if clock:
        missing = sorted(set(env["gaits"]) - set(stride_periods or {}))
        if missing:
            raise ValueError(f"an actor with the clip clock needs the stride periods of gaits {missing}")
        extra["clock"] = {
            "stride_period_s": {g: float(stride_periods[g]) for g in env["gaits"]},
            "law": "p = 0 at the start; p <- (p + control_dt / stride_period_s[gait]) mod 1 after each "
            "control step; the observation's clip_clock is (sin 2 pi p, cos 2 pi p)",
        }
    return {
        "format": FORMAT,
        "version": VERSION,
        "experiment": experiment["name"],
        "iteration": int(iteration),
        "commit": commit or provenance.commit(),
        "observation": {
            "size": size,
            "terms": [t._asdict() for t in terms],
            "normalization": f"clip((o - obs_mean) / sqrt(obs_var + {NORMALIZER_EPS}), "
            f"-{NORMALIZER_CLIP}, {NORMALIZER_CLIP})",
        },
        "gaits": list(env["gaits"]),
        "command": {
            "axes": ["vx (m/s, base frame)", "vy (m/s, base frame)", "wz (rad/s)"],
            "max_abs": list(env["command"]["c_max"]),
        },
        "joints": list(robot.JOINT_NAMES),
        "default_joint_pos": robot.DEFAULT_JOINT_POS.tolist(),
        "action_scale": env["action_scale"],
        "kp": env["kp"],
        "kd": env["kd"],
        "effort_limit": robot.EFFORT_LIMIT.tolist(),
        "control_dt": robot.PHYSICS_DT * env["substeps"],
        "physics_dt": robot.PHYSICS_DT,
        "pd_law": "tau = clip(kp * (default_joint_pos + action_scale * a - q) - kd * qdot, -effort, effort)",
        "network": network_description(learner["actor"], learner["gamma_r"], size),
        "arrays": {
            "obs_mean": [size],
            "obs_var": [size],
            "log_std": [robot.NUM_JOINTS],
            "actor/...": "Flax parameters, '/'-joined paths",
        },
        **extra,
    }


def write_export(out_dir: Path | str, actor_params, obs_mean, obs_var, log_std, description: dict) -> Path:
    """Write ``policy.npz`` then ``policy.json`` into ``out_dir`` atomically; returns ``out_dir``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    arrays = {f"actor/{k}": v for k, v in flatten_params(actor_params).items()}
    arrays.update(
        obs_mean=np.asarray(obs_mean, np.float32),
        obs_var=np.asarray(obs_var, np.float32),
        log_std=np.asarray(log_std, np.float32),
    )
    write_atomic(out_dir / POLICY_NPZ, lambda fh: np.savez(fh, **arrays))
    text = json.dumps(description, indent=1).encode()
    write_atomic(out_dir / POLICY_JSON, lambda fh: fh.write(text))
    return out_dir


REQUIRED_FIELDS = (
    "format",
    "version",
    "observation",
    "gaits",
    "joints",
    "default_joint_pos",
    "action_scale",
    "kp",
    "kd",
    "effort_limit",
    "control_dt",
    "command",
    "network",
)


def _is_number(x) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def _check_number(desc: dict, field: str, where: Path, minimum: float, strict: bool = True) -> None:
    x = desc[field]
    ok = _is_number(x) and (x > minimum if strict else x >= minimum)
    if not ok:
        bound = f"{'>' if strict else '>='} {minimum:g}"
        raise ExportError(f"{where}: field '{field}' is {x!r}, expected a finite number {bound}")


def _check_numbers(values, field: str, where: Path, length: int, positive: bool = False) -> None:
    ok = isinstance(values, list) and len(values) == length and all(_is_number(v) for v in values)
    if not ok or (positive and min(values) <= 0):
        kind = "positive finite numbers" if positive else "finite numbers"
        raise ExportError(f"{where}: field '{field}' is {values!r}, expected a list of {length} {kind}")


def validate_description(desc: dict, where: Path) -> None:
    """Refuse a ``policy.json`` whose fields the loaders use are missing or out of range, naming the field:
    the PD law's gains, scale, limits and time step, the joint order (it must be
    :data:`omnimimic_jax.core.robot.JOINT_NAMES`: the actor's inputs and outputs follow it), the gaits
    (as many as the observation's one-hot code), the command bounds and the network kind."""
    for field in REQUIRED_FIELDS:
        if field not in desc:
            raise ExportError(f"{where}: field '{field}' is missing")
    if desc["format"] != FORMAT:
        raise ExportError(f"{where}: field 'format' is '{desc['format']}', expected '{FORMAT}'")
    if desc["version"] != VERSION:
        raise ExportError(f"{where}: field 'version' is {desc['version']}, this code reads {VERSION}")
    if desc["joints"] != list(robot.JOINT_NAMES):
        raise ExportError(
            f"{where}: field 'joints' is {desc['joints']!r}, expected the robot's joint order "
            f"{list(robot.JOINT_NAMES)}"
        )
    n = len(robot.JOINT_NAMES)
    _check_numbers(desc["default_joint_pos"], "default_joint_pos", where, n)
    _check_numbers(desc["effort_limit"], "effort_limit", where, n, positive=True)
    for field in ("kp", "action_scale", "control_dt"):
        _check_number(desc, field, where, 0.0)
    _check_number(desc, "kd", where, 0.0, strict=False)
    command = desc["command"]
    if not isinstance(command, dict) or "max_abs" not in command:
        raise ExportError(f"{where}: field 'command' is {command!r}, expected an object with 'max_abs'")
    _check_numbers(command["max_abs"], "command.max_abs", where, 3, positive=True)
    obs = desc["observation"]
    if (
        not isinstance(obs, dict)
        or not isinstance(obs.get("terms"), list)
        or not isinstance(obs.get("size"), int)
    ):
        raise ExportError(f"{where}: field 'observation' needs an integer 'size' and a list of 'terms'")
    gaits = desc["gaits"]
    known = (
        isinstance(gaits, list) and gaits and all(g in GAITS for g in gaits) and len(set(gaits)) == len(gaits)
    )
    if not known:
        raise ExportError(
            f"{where}: field 'gaits' is {gaits!r}, expected a non-empty list of distinct gaits of "
            f"{list(GAITS)}"
        )
    code = [t for t in obs["terms"] if isinstance(t, dict) and t.get("name") == "gait_one_hot"]
    if code and code[0].get("size") != len(GAITS):
        raise ExportError(
            f"{where}: field 'observation.terms': the gait code 'gait_one_hot' has {code[0].get('size')} "
            f"entries, expected {len(GAITS)} (one per gait of {list(GAITS)}, in that order)"
        )
    kind = desc["network"].get("kind") if isinstance(desc["network"], dict) else None
    if kind not in ("smp", "dense"):
        raise ExportError(f"{where}: field 'network.kind' is {kind!r}, expected 'smp' or 'dense'")


def export_dir(source: Path | str) -> Path:
    """The export in ``source``: a run directory's ``policy/`` when it holds one, else ``source``."""
    source = Path(source)
    run_export = source / "policy"
    return run_export if (run_export / POLICY_JSON).is_file() else source


def exported_iteration(source: Path | str) -> int | None:
    """The training iteration of the export in ``source`` (a run directory or an export directory), None
    when it holds none. A run exports its policy at every save, beside its state, so for a run whose
    state stayed behind (``experiments/jobs/sweep.sh`` packs finished variants without it) this is how
    far it trained."""
    path = export_dir(source) / POLICY_JSON
    if not path.is_file():
        return None
    try:
        iteration = json.loads(path.read_text()).get("iteration")
    except (json.JSONDecodeError, AttributeError) as e:
        raise ExportError(f"{path}: not a JSON object ({e})") from e
    if not isinstance(iteration, int) or isinstance(iteration, bool) or iteration < 0:
        raise ExportError(f"{path}: field 'iteration' is {iteration!r}, expected an integer >= 0")
    return iteration


def read_export(directory: Path | str) -> tuple[dict, dict[str, np.ndarray]]:
    """(description, arrays) of an export; raises :class:`ExportError` naming what is wrong."""
    directory = Path(directory)
    json_path, npz_path = directory / POLICY_JSON, directory / POLICY_NPZ
    for path in (json_path, npz_path):
        if not path.is_file():
            raise ExportError(f"{path}: missing (an export holds {POLICY_JSON} and {POLICY_NPZ})")
    try:
        desc = json.loads(json_path.read_text())
    except json.JSONDecodeError as e:
        raise ExportError(f"{json_path}: not valid JSON ({e})") from e
    if not isinstance(desc, dict):
        raise ExportError(f"{json_path}: expected a JSON object, got {type(desc).__name__}")
    validate_description(desc, json_path)
    try:
        with np.load(npz_path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except Exception as e:  # zipfile / zlib errors of a truncated or foreign file
        raise ExportError(
            f"{npz_path}: cannot be read ({type(e).__name__}: truncated, damaged or not written by "
            "experiments.export); export the run again"
        ) from e
    size = desc["observation"]["size"]
    expected = {"obs_mean": (size,), "obs_var": (size,), "log_std": (len(desc["joints"]),)}
    for name, shape in expected.items():
        if name not in arrays:
            raise ExportError(f"{npz_path}: array '{name}' is missing")
        if arrays[name].shape != shape:
            raise ExportError(f"{npz_path}: array '{name}' has shape {arrays[name].shape}, expected {shape}")
    if not any(k.startswith("actor/") for k in arrays):
        raise ExportError(f"{npz_path}: no actor parameters ('actor/...' arrays)")
    if sum(t["size"] for t in desc["observation"]["terms"]) != size:
        raise ExportError(f"{json_path}: field 'observation.terms' sizes do not add up to {size}")
    return desc, arrays


def actor_params(arrays: dict[str, np.ndarray]) -> dict:
    """The nested Flax parameter tree of the actor from an export's arrays."""
    return unflatten_params({k[len("actor/") :]: v for k, v in arrays.items() if k.startswith("actor/")})
