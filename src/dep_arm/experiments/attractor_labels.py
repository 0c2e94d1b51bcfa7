"""The attractor classes of the attractor maps (Fig. 2B), as integer labels, shared by the
classifier (:mod:`.attractors`) and the basin measures (:mod:`.attractor_basins`)."""

ZERO, PERIOD2, ROTATION = 0, 1, 2
CLASS_NAMES = {ZERO: "zero", PERIOD2: "period-2", ROTATION: "rotation"}
