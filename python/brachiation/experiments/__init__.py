"""The paper's experiments, each a function that writes metrics, arrays and figures to a folder.

- :mod:`.tracking` — plan the paper's swing and track it with the MPC at 1 kHz (the main job);
- :mod:`.avoidance` — plans without and with the obstacle constraint, tracked runs, clearances;
- :mod:`.robustness` — a free disc on the path, hit mid-swing; MPC against the baselines;
- :mod:`.sweep` — the arm-length ratio × swing time energy study, parallel and resumable.
"""
