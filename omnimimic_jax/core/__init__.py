"""The bottom layer, shared by every other: the Go2's constants and the conventions that bite (joint order,
quaternion order, base-velocity frames, left-right reflection, the observation layout), its Pinocchio
dynamics, and the plumbing of every entry point (atomic writes, input errors, provenance, sweepable
settings). Modules here import nothing from the layers above."""
