"""The paper's constants in one place (Birrell, Abdulali & Iida 2022; DESIGN.md where it is silent).

Every default that is the paper's refers here: the tasks' tolerance, the circle driver's speed, the
C0 grid and the protocols' sizes. Imports nothing of dep_arm.
"""

from __future__ import annotations

import math

#: Success tolerance ε of both tasks (§2.4-2.5): [m] on the end effector's distance to a reach
#: target, [m²] on the circle's mean squared radius error over one rotation.
TOLERANCE = 0.01
#: Joint 1 speed ω of the circle driver (eq 12) [rad/step]: one rotation in 100 steps. The paper
#: does not give it (DESIGN.md §2).
OMEGA = 2 * math.pi / 100
#: The C0 grid of Fig. 3B: values per entry, evenly spaced on [GRID_LOW, GRID_HIGH].
GRID_SIZE = 8
GRID_LOW = -1.0
GRID_HIGH = 1.0
