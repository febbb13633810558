"""Marks the gaps of an exercise file: ``gap("what to write")`` raises ExerciseGap."""


class ExerciseGap(Exception):
    """Raised by a part of an exercise that the student has not written yet."""


def gap(what: str):
    raise ExerciseGap(f"not written yet: {what}")
