"""A trained policy outside training: the export format, the NumPy actor that runs it, and the
sim-to-sim loop in native MuJoCo."""
