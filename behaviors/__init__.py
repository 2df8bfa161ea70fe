"""The TRACE tree's behaviours, one per stage; thin: they call ``app/`` and ``skills/``.

Each behaviour's ``__init__`` stores its configuration; ``setup(**kwargs)`` takes the handles
the tree hands every behaviour (see :func:`behaviors.handles.take_handles`); the blackboard
keys it reads and writes are registered in ``__init__`` (names in :mod:`app.tree.keys`).
"""
