"""OpenStreetMap tag values read as numbers: lengths, storey counts and compass directions.

Mappers write what they see: ``height=12``, ``12 m``, ``40 ft``, ``12,5``,
``10;12`` (one value per part of the building), ``tall``. Each reader
returns the value and how it was read (:class:`Reading`), so that
``scene from-osm`` can say in one summary line how many values fell back to
a default and why. A list gives its largest value: the tallest part of a
building is the one that hides what stands behind it.
"""

from __future__ import annotations

import math
import re
from typing import NamedTuple

# Metres per unit of the units OSM's wiki lists for lengths (https://wiki.openstreetmap.org/wiki/Map_features/Units).
UNITS_M = {"m": 1.0, "metre": 1.0, "metres": 1.0, "meter": 1.0, "meters": 1.0, "km": 1000.0, "cm": 0.01,
           "ft": 0.3048, "feet": 0.3048, "'": 0.3048, "mi": 1609.344, "nmi": 1852.0}
_NUMBER = r"[-+]?\d+(?:[.,]\d+)?"
_LENGTH = re.compile(rf"^\s*({_NUMBER})\s*([a-z']*)\s*$")
_FEET_INCHES = re.compile(rf"^\s*({_NUMBER})\s*'\s*({_NUMBER})\s*\"\s*$")   # 12'6"
# Compass points as degrees clockwise from north (camera:direction may be written so).
COMPASS = {name: 22.5 * k for k, name in enumerate(
    ("N", "NNE", "NE", "ENE", "E", "ESE", "SE", "SSE", "S", "SSW", "SW", "WSW", "W", "WNW", "NW", "NNW"))}


class Reading(NamedTuple):
    """A tag's value as a number, and how it was read.

    value : the number, or None when the tag is missing or unreadable.
    how : ``"plain"`` (a bare number), ``"unit"`` (with a unit converted), ``"list"``
        (the largest of a ``;`` list), ``"missing"`` (no tag) or ``"unreadable"``.
    """

    value: float | None
    how: str


def _number(text: str) -> float:
    return float(text.replace(",", "."))


def _one_length(text: str) -> Reading:
    m = _FEET_INCHES.match(text)
    if m:
        return Reading(_number(m[1]) * 0.3048 + _number(m[2]) * 0.0254, "unit")
    m = _LENGTH.match(text.lower())
    if not m:
        return Reading(None, "unreadable")
    value, unit = _number(m[1]), m[2]
    if not unit:
        return Reading(value, "plain")
    if unit not in UNITS_M:
        return Reading(None, "unreadable")
    return Reading(value * UNITS_M[unit], "unit")


def _largest(text: str | None, one) -> Reading:
    if text is None or not str(text).strip():
        return Reading(None, "missing")
    parts = [p for p in str(text).split(";") if p.strip()]
    readings = [one(p) for p in parts]
    values = [r.value for r in readings if r.value is not None and math.isfinite(r.value)]
    if not values or len(values) < len(readings):
        return Reading(None, "unreadable")
    if len(readings) > 1:
        return Reading(max(values), "list")
    return readings[0]


def read_length(text: str | None) -> Reading:
    """A length tag (``height``, ``width``, ``min_height``) in metres; a negative one is unreadable."""
    r = _largest(text, _one_length)
    return Reading(None, "unreadable") if r.value is not None and r.value < 0 else r


def read_count(text: str | None) -> Reading:
    """A storey count (``building:levels``, ``roof:levels``): a number >= 0, a fraction allowed (2.5 storeys)."""
    def one(part: str) -> Reading:
        try:
            value = _number(part.strip())
        except ValueError:
            return Reading(None, "unreadable")
        return Reading(value, "plain") if value >= 0 else Reading(None, "unreadable")

    return _largest(text, one)


def read_direction(text: str | None) -> Reading:
    """``camera:direction``: degrees clockwise from north (a number or a compass point), in [0, 360)."""
    if text is None or not str(text).strip():
        return Reading(None, "missing")
    t = str(text).strip().upper()
    if t in COMPASS:
        return Reading(COMPASS[t], "unit")
    try:
        value = _number(t)
    except ValueError:
        return Reading(None, "unreadable")
    return Reading(value % 360.0, "plain") if math.isfinite(value) else Reading(None, "unreadable")
