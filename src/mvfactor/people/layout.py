"""How several people share one point axis: person-major blocks of the same keypoints.

Everything after the association (calibration, triangulation, the world frame) works on
ordinary :class:`~mvfactor.Tracks` and 3-D points whose point axis holds every person's
keypoints, person 1's first. Each such point is labelled ``"N:keypoint"``
(:func:`person_point`), person numbers counting from 1; the writers split the labels
again (:func:`split_person_point`) into a ``person`` column, one TRC/C3D per person, or
movement's ``individuals`` dimension.
"""

from __future__ import annotations

from collections.abc import Sequence

from mvfactor.errors import InputError

__all__ = ["people_of_points", "person_point", "person_points", "split_person_point"]

SEPARATOR = ":"


def person_point(person: int, keypoint: str) -> str:
    """Return the label of ``person``'s ``keypoint`` on the shared point axis."""
    return f"{int(person)}{SEPARATOR}{keypoint}"


def person_points(people: Sequence[int], keypoints: Sequence[str]) -> tuple[str, ...]:
    """Return the labels of every person's keypoints, person-major."""
    return tuple(person_point(p, k) for p in people for k in keypoints)


def split_person_point(label: str) -> tuple[int, str]:
    """Return ``(person, keypoint)`` of a label made by :func:`person_point`."""
    number, sep, keypoint = label.partition(SEPARATOR)
    if not sep or not number.isdigit() or not keypoint:
        raise InputError(f"Expected a point label 'N{SEPARATOR}keypoint', got {label!r}.")
    return int(number), keypoint


def people_of_points(points: Sequence[str]) -> list[int] | None:
    """Each point's person when the labels are several people's (``"N:keypoint"``), else None."""
    try:
        people = [split_person_point(label)[0] for label in points]
    except InputError:
        return None
    return people if len(set(people)) > 1 else None
