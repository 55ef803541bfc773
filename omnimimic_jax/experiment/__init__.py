"""The application layer: an experiment's typed config (``config.py``: its JSON, ``--set`` overrides and
differences) and the assembly and run loop over it (``run.py``: the env and trainer of a config, exports,
time-limited resumable runs, trained together as one program where they may be) and how far a run has
trained, asked without building it (``progress.py``). The entry points in
``experiments/`` are thin leaves over these."""
