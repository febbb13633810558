"""The robot's world: chemical fields, the target, and the detectors that read them."""
