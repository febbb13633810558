"""The controller shared by every backend: CPGs, locomotion mapping, Motor Map."""
