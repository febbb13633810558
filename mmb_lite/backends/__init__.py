"""Physics backends. Only this package touches a physics engine.

A backend is a ``mmb_lite.backends`` plugin implementing :class:`~.base.Backend`.
"""
