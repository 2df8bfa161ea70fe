"""The blackboard keys the behaviours share: the tree's data API, absolute names.

Each behaviour registers the keys it reads and writes (READ / WRITE) under these names; nothing
else goes through the blackboard. The values are the typed values of
:mod:`app.tree.episode_state`, the perception result and the image.
"""

from __future__ import annotations

#: int: the observation index t of the current step (0 for the first image).
STEP = "/episode/step"
#: EpisodeEnd | None: set once the episode is over (resolved, T_max, nothing to do, a fault).
END = "/episode/end"
#: np.ndarray: the RGB image of the current step.
IMAGE = "/observation/image"
#: PerceptionResult: what perception made of the current image.
PERCEPTION = "/perception/result"
#: tuple[SceneObject, ...]: the objects that hide part of a cable in the current image.
OCCLUDING = "/perception/occluding_objects"
#: ActionChoice | None: the primitive chosen for this step, planned and ready to run.
CHOICE = "/act/choice"
#: StepAction | None: what this step did (chosen, tried, outcome), for the episode record.
ACTION = "/act/record"
#: AttemptMemory: every primitive tried so far and whether it changed anything.
MEMORY = "/act/memory"

ALL = (STEP, END, IMAGE, PERCEPTION, OCCLUDING, CHOICE, ACTION, MEMORY)
