"""railcorr.study — named studies built on the growth loop, the sweep and the screening model.

:mod:`railcorr.study.mechanism` splits the wear at a corrugation's line into its parts (the
amount from the normal force, the creepage and the non-steady rest; the placement by the patch's
shift over the corrugated surface), the measurement behind ``docs/paper.md``.
"""
