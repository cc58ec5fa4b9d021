"""A default QGIS style stored in a GeoPackage: its ``layer_styles`` table, which QGIS reads
(and writes, with "Save as default") to draw a layer the moment it is opened.

:func:`write_speed_style` colours a line layer by a speed field (a graduated renderer of
:data:`SPEED_COLOURS`, slow dark to fast yellow, in equal classes from 0 to the fastest).
"""

from __future__ import annotations

import math
import os
from xml.sax.saxutils import quoteattr

import numpy as np

SPEED_COLOURS = ((68, 1, 84), (59, 82, 139), (33, 145, 140), (94, 201, 98), (253, 231, 37))
"""Matplotlib's viridis at five even steps (RGB), slow to fast."""
LINE_WIDTH_MM = 1.2
GDAL_TZ_UTC = 100
"""GDAL's time-zone flag for UTC (pyogrio's ``gdal_tz_offsets``): stored with a ``Z``."""
GEOMETRY_COLUMN = "geom"
"""The geometry column GDAL gives a GeoPackage layer (QGIS matches a style on it)."""


def class_edges(max_speed_m_s: float, classes: int = len(SPEED_COLOURS)) -> np.ndarray:
    """Equal class edges (m/s) from 0 to the fastest speed rounded up to 0.5 m/s."""
    top = max(0.5, math.ceil(float(max_speed_m_s) * 2.0) / 2.0)
    return np.linspace(0.0, top, classes + 1)


def speed_qml(field: str, max_speed_m_s: float) -> str:
    """A QGIS QML document: a graduated line renderer on ``field`` (m/s)."""
    edges = class_edges(max_speed_m_s)
    ranges = "\n".join(
        f'   <range symbol="{k}" lower="{lo:.6g}" upper="{hi:.6g}" render="true" '
        f'label="{lo:.2f} – {hi:.2f} m/s"/>'
        for k, (lo, hi) in enumerate(zip(edges[:-1], edges[1:], strict=True)))
    symbols = "\n".join(
        f'   <symbol type="line" name="{k}" alpha="1" clip_to_extent="1" force_rhr="0">\n'
        f'    <layer class="SimpleLine" enabled="1" locked="0" pass="0">\n'
        f'     <Option type="Map">\n'
        f'      <Option name="line_color" type="QString" value="{r},{g},{b},255"/>\n'
        f'      <Option name="line_width" type="QString" value="{LINE_WIDTH_MM}"/>\n'
        f'      <Option name="line_width_unit" type="QString" value="MM"/>\n'
        f'      <Option name="capstyle" type="QString" value="round"/>\n'
        f'     </Option>\n'
        f'    </layer>\n'
        f'   </symbol>'
        for k, (r, g, b) in enumerate(SPEED_COLOURS))
    return ("<!DOCTYPE qgis PUBLIC 'http://mrcc.com/qgis.dtd' 'SYSTEM'>\n"
            '<qgis version="3.28.0" styleCategories="Symbology">\n'
            f' <renderer-v2 type="graduatedSymbol" attr={quoteattr(field)} '
            'graduatedMethod="GraduatedColor" symbollevels="0" enableorderby="0" '
            'forceraster="0">\n'
            f'  <ranges>\n{ranges}\n  </ranges>\n'
            f'  <symbols>\n{symbols}\n  </symbols>\n'
            ' </renderer-v2>\n'
            '</qgis>\n')


def write_speed_style(gpkg: str | os.PathLike[str], layer: str, field: str,
                      max_speed_m_s: float) -> None:
    """Append a ``layer_styles`` table to the GeoPackage ``gpkg`` with one default style for
    ``layer``: its lines coloured by ``field`` (:func:`speed_qml`)."""
    from datetime import UTC, datetime

    from pyogrio.raw import write

    def text(value: str) -> np.ndarray:
        return np.array([value], dtype=object)

    now = np.array([datetime.now(UTC).replace(tzinfo=None)], dtype="datetime64[ms]")
    columns = {"f_table_catalog": text(""), "f_table_schema": text(""),
               "f_table_name": text(layer), "f_geometry_column": text(GEOMETRY_COLUMN),
               "styleName": text(f"{layer} by {field}"),
               "styleQML": text(speed_qml(field, max_speed_m_s)), "styleSLD": text(""),
               "useAsDefault": np.array([True]),
               "description": text(f"{layer} coloured by {field} (m/s), written by "
                                   "ompl_terrain"),
               "owner": text(""), "ui": text(""), "update_time": now}
    write(str(gpkg), None, list(columns.values()), list(columns), layer="layer_styles",
          driver="GPKG", append=True, gdal_tz_offsets={"update_time": np.full(1, GDAL_TZ_UTC,
                                                                               np.int32)})
