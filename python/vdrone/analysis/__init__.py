"""Analyses behind the study's surprises, each with its report in ``docs/``.

* :mod:`~vdrone.analysis.axis_coupling_model` — the linear model of the cascade on one horizontal
  axis (why the VDO loses its damping under a large lift loss), gains from ``preset("paper")``;
* :mod:`~vdrone.analysis.axis_coupling` — that model checked against the simulator
  (``docs/VDO_AXIS_COUPLING.md``; command line ``scripts/vdo_axis_coupling.py``);
* :mod:`~vdrone.analysis.hover_thrust` — why the PX4-style hover-thrust estimator diverges, with
  the estimator of the wheel replayed on logged flights (``docs/PX4_HOVER_THRUST.md``; command line
  ``scripts/px4_hover_thrust.py``).

These need scipy (``pip install vdrone[analysis]``).
"""
