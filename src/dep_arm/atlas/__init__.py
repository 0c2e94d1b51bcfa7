"""C0 as an interface: the reach-space atlas as an index a reach can query, verified answers from it.

:mod:`.index` builds the index from a coverage sweep's parts and ranks candidates for a (start,
target) pair; :mod:`.identity` refuses an atlas made for another arm, DEP parameters, rollout
length, grid or ε; :mod:`.reach` verifies the candidates from the actual start and falls back to
the search; :mod:`.basins` measures whether neighbouring C0 reach the same places.
"""

from dep_arm.atlas.identity import AtlasMismatchError
from dep_arm.atlas.index import AtlasIndex, Candidate, open_atlas
from dep_arm.atlas.reach import AtlasAnswer, atlas_reach

__all__ = ["AtlasAnswer", "AtlasIndex", "AtlasMismatchError", "Candidate", "atlas_reach", "open_atlas"]
