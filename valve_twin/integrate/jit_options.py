"""Compiler options of the valve integrator's compiled functions.

Pure module. FASTMATH lets LLVM fuse a multiply and an add into one instruction (FMA:
one rounding instead of two) and nothing else: no assumption that values are finite
(the steppers detect a non-finite step and the driver reports it as a status), no
reassociation. Measured (paired A/B, 15 pairs, session 10): the full-stroke chatter
cells 5-8 % faster.
"""

from __future__ import annotations

FASTMATH = {'contract'}
