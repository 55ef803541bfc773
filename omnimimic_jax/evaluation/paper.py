"""The paper's published numbers that our evaluations are compared with (one home for each)."""

from __future__ import annotations

# Fig. 6 / Sec. IV: OmniMimic's all-gait agreement (%) on the fine 41 x 41 x 31 grid, (vx, vy, wz).
FINE_AGREEMENT = (90.0, 86.2, 79.4)

# Fig. 7 / Sec. IV-B: what each method's trot did for the eight combined commands (the paper gives no
# counts for the baselines, only these words).
FIG7_WORDS = {
    "AMP": "remained nearly stationary for negative longitudinal commands and moved mainly forward for "
    "positive ones",
    "APEX": "tracked yaw closely but showed weak lateral motion",
    "OmniMimic": "followed all eight combined translational and yaw commands",
}

# Table II: per gait and the mean row, each method's (q, h, x_ee, Cmd, Grid-9^3).
COLUMNS = ("q", "h", "x_ee", "cmd", "grid9")
AMP, APEX, OURS = "AMP", "APEX", "OmniMimic"
PER_GAIT = {
    "trot": {
        AMP: (0.2530, 0.0257, 0.0625, 0.4175, 1.0323),
        APEX: (0.2637, 0.0229, 0.0634, 0.2021, 0.7711),
        OURS: (0.2681, 0.0270, 0.0624, 0.2140, 0.1928),
    },
    "pace": {
        AMP: (0.2624, 0.0274, 0.0629, 0.3674, 0.9804),
        APEX: (0.2091, 0.0221, 0.0497, 0.2494, 0.8210),
        OURS: (0.2041, 0.0243, 0.0457, 0.2549, 0.2009),
    },
    "canter": {
        AMP: (0.3793, 0.0260, 0.0979, 0.4371, 1.1748),
        APEX: (0.4214, 0.0425, 0.0930, 0.3588, 0.7061),
        OURS: (0.4017, 0.0473, 0.0833, 0.2647, 0.2844),
    },
    "pronk": {
        AMP: (0.2534, 0.0774, 0.0558, 0.2533, 1.0079),
        APEX: (0.2423, 0.0702, 0.0567, 0.1664, 0.8273),
        OURS: (0.1769, 0.0443, 0.0374, 0.1729, 0.4738),
    },
    "mean": {
        AMP: (0.2870, 0.0391, 0.0698, 0.3688, 1.0488),
        APEX: (0.2841, 0.0394, 0.0657, 0.2442, 0.7814),
        OURS: (0.2627, 0.0357, 0.0572, 0.2266, 0.2880),
    },
}


def ours(results: dict, gait: str) -> list[float | None]:
    """Our values of Table II's :data:`COLUMNS` for ``gait`` (or ``"mean"``) from an evaluation's
    ``results.json`` (the reference protocol's q, h, x_ee, Cmd and Grid-9^3); None where a protocol has
    not run."""
    ref, g9 = results.get("reference"), results.get("grid9")
    values = []
    for col in COLUMNS:
        if col == "grid9":
            values.append(None if g9 is None else (g9["mean"] if gait == "mean" else g9["per_gait"][gait]))
        else:
            values.append(
                None if ref is None else (ref["mean"] if gait == "mean" else ref["gait_mean"][gait])[col]
            )
    return values
