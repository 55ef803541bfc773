"""The paper's published numbers that our evaluations are compared with (one home for each)."""

from __future__ import annotations

# Fig. 6 / Sec. IV: OmniMimic's all-gait agreement (%) on the fine 41 x 41 x 31 grid, (vx, vy, wz).
FINE_AGREEMENT = (90.0, 86.2, 79.4)
