"""A mosaic of raster tiles read as one raster, by windows: nothing reads the whole mosaic.

National LiDAR comes as thousands of 1 km tiles. A mosaic source is any of:

* a GDAL VRT (``.vrt``), read as it is, after checking that every file it names exists;
* a directory of GeoTIFF/COG tiles (``*.tif``, ``*.tiff``), or a glob (``tiles/*.tif``);
* a tile index (``.gpkg``): a GeoPackage of footprints with a ``location`` field naming
  each tile, as ``gdaltindex`` writes (relative locations are relative to the index).

:func:`open_mosaic` reads only the tiles' headers, checks that they can form one grid (one
CRS, one square resolution, pixel edges on one lattice, north-up, one scale and offset;
otherwise a :class:`~ompl_terrain.errors.TerrainError` names the tile), that tiles which
overlap agree on their shared cells, and describes them as a VRT: GDAL then reads a window
from only the tiles it touches. Cells no tile covers are nodata. Tiles may differ in size.
A single GeoTIFF is a mosaic of one tile, so callers can treat every raster source alike.

rasterio has no ``gdalbuildvrt``; :func:`vrt_xml` writes the few lines of VRT it needs.
"""

from __future__ import annotations

import glob
import math
import os
import xml.etree.ElementTree as ET
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rasterio
import rasterio.dtypes
from affine import Affine
from rasterio.crs import CRS
from rasterio.errors import RasterioError
from rasterio.io import DatasetReader
from rasterio.windows import Window

from ompl_terrain.errors import TerrainError

TILE_SUFFIXES = (".tif", ".tiff")
"""Suffixes of the tiles a directory or a glob contributes (case-insensitive)."""

MOSAIC_SUFFIXES = (".vrt", ".gpkg")
"""Suffixes of the files that describe a mosaic (a VRT, a tile index)."""

LOCATION_FIELD = "location"
"""The tile index's field naming each tile (``gdaltindex``'s default ``-tileindex``)."""

GRID_TOLERANCE_PX = 1e-6
"""How far (pixels) a tile's edge may sit off the mosaic's lattice and still be on it."""

GLOB_CHARS = frozenset("*?[")


def is_glob(source: str | os.PathLike[str]) -> bool:
    """Whether ``source`` is a glob pattern: it holds ``*``, ``?`` or ``[`` and names no
    existing file or folder (``dtm[1].tif`` is a file's name when that file exists)."""
    return bool(GLOB_CHARS & set(str(source))) and not Path(source).exists()


def is_mosaic_source(source: str | os.PathLike[str]) -> bool:
    """Whether ``source`` names a mosaic (a directory, a glob, a VRT or a tile index) rather
    than a single raster or point file."""
    path = Path(source)
    return is_glob(source) or path.is_dir() or path.suffix.lower() in MOSAIC_SUFFIXES


def source_exists(source: str | os.PathLike[str]) -> bool:
    """Whether ``source`` is there to be opened: a file, a directory, or a glob (an empty
    directory or a glob that matches nothing fails later, in :func:`open_mosaic`, with the
    reason)."""
    path = Path(source)
    return is_glob(source) or path.is_file() or path.is_dir()


def source_name(source: str | os.PathLike[str]) -> str:
    """A short name for a terrain source: a file's stem, a directory's name, a glob's
    folder."""
    path = Path(source)
    if is_glob(source):
        parents = [p for p in path.parents if not is_glob(p)]
        return (parents[0].name if parents else "") or "mosaic"
    return path.name if path.is_dir() else path.stem


@dataclass(frozen=True)
class Tile:
    """One tile's header: where it lies in the mosaic and how its values are stored."""

    path: Path
    width: int
    height: int
    col_off: int
    """Column of the tile's west edge in the mosaic's grid (cells)."""
    row_off: int
    """Row of the tile's north edge in the mosaic's grid (cells)."""
    dtype: str
    nodata: float | None

    @property
    def window(self) -> Window:
        """The tile's cells as a window of the mosaic."""
        return Window(self.col_off, self.row_off, self.width, self.height)


@dataclass(frozen=True)
class Mosaic:
    """Tiles on one grid; :meth:`open` reads them as one raster (a VRT)."""

    source: Path
    tiles: tuple[Tile, ...]
    crs: CRS | None
    transform: Affine
    """North-up transform of the whole mosaic (its north-west corner, cell size)."""
    width: int
    height: int
    dtype: str
    nodata: float | None
    scale: float
    offset: float
    unit: str
    vrt: str
    """The VRT the mosaic is read through: a ``.vrt`` file's path, or VRT XML text."""

    @property
    def resolution_m(self) -> float:
        """Cell size (m)."""
        return float(self.transform.a)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(xmin, ymin, xmax, ymax)`` of the mosaic (m, its CRS)."""
        t = self.transform
        return (t.c, t.f + self.height * t.e, t.c + self.width * t.a, t.f)

    def open(self) -> DatasetReader:
        """The mosaic as an open rasterio dataset (close it after use)."""
        try:
            return rasterio.open(self.vrt)
        except (RasterioError, OSError) as exc:
            raise TerrainError(f"{self.source}: cannot open the mosaic: {exc}") from exc

    def tiles_in(self, bounds: tuple[float, float, float, float]) -> list[Tile]:
        """The tiles that ``bounds = (xmin, ymin, xmax, ymax)`` (m) overlaps."""
        # (rasterio.windows.from_bounds would do, but warns of Affine's deprecated `*`)
        t = self.transform
        xmin, ymin, xmax, ymax = bounds
        c0, c1 = (xmin - t.c) / t.a, (xmax - t.c) / t.a
        r0, r1 = (ymax - t.f) / t.e, (ymin - t.f) / t.e
        return [t for t in self.tiles if t.col_off < c1 and t.col_off + t.width > c0
                and t.row_off < r1 and t.row_off + t.height > r0]

    def describe(self) -> str:
        """``"a mosaic of N tiles spanning x [..], y [..] (m, CRS)"``, for messages."""
        xmin, ymin, xmax, ymax = self.bounds
        crs = self.crs.to_string() if self.crs is not None else "no CRS"
        return (f"a mosaic of {len(self.tiles)} tile{'s' if len(self.tiles) != 1 else ''} "
                f"spanning x [{xmin:.0f}, {xmax:.0f}], y [{ymin:.0f}, {ymax:.0f}] (m, {crs})")


def tile_paths(source: str | os.PathLike[str], label: str = "raster") -> list[Path]:
    """The tiles ``source`` names, sorted; a clear error when it names none, or names files
    that are missing."""
    path = Path(source)
    if is_glob(source):
        found = sorted(Path(p) for p in glob.glob(os.fspath(source))
                       if Path(p).is_file())
        if not found:
            raise TerrainError(f"{label} pattern {source} matches no file")
        return found
    if path.is_dir():
        found = sorted(p for p in path.iterdir()
                       if p.is_file() and p.suffix.lower() in TILE_SUFFIXES)
        if not found:
            raise TerrainError(f"{label} directory {path} holds no GeoTIFF tile "
                               f"({', '.join('*' + s for s in TILE_SUFFIXES)})")
        return found
    if not path.is_file():
        raise TerrainError(f"{label} file {path} does not exist or is not a file")
    suffix = path.suffix.lower()
    if suffix == ".vrt":
        return _vrt_sources(path, label)
    if suffix == ".gpkg":
        return _index_locations(path, label)
    return [path]


def _vrt_sources(path: Path, label: str) -> list[Path]:
    """The files a VRT's sources name (relative ones resolved against the VRT's folder);
    an error naming the first that is missing: GDAL would open the VRT and fail only when a
    read reaches it, or fill its cells with nodata."""
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise TerrainError(f"{label} VRT {path} is not readable VRT XML: {exc}") from exc
    files: list[Path] = []
    for elem in root.iter("SourceFilename"):
        name = (elem.text or "").strip()
        if not name or name.startswith("/vsi"):
            continue  # (a GDAL virtual file: its existence is GDAL's to check)
        relative = elem.get("relativeToVRT", "0") == "1"
        tile = path.parent / name if relative else Path(name)
        if not tile.is_file():
            raise TerrainError(f"{label} VRT {path}: its source {tile} does not exist")
        if tile not in files:
            files.append(tile)
    if not files:
        raise TerrainError(f"{label} VRT {path} names no source file")
    return files


def _index_locations(path: Path, label: str) -> list[Path]:
    """The tiles a tile index (GeoPackage) names in its ``location`` field."""
    import pyogrio
    from pyogrio.errors import DataLayerError, DataSourceError

    try:
        fields = [str(f) for f in pyogrio.read_info(path)["fields"]]
    except (DataSourceError, DataLayerError, OSError) as exc:
        raise TerrainError(f"{label} tile index {path} is not a readable GeoPackage: "
                           f"{exc}") from exc
    field = next((f for f in fields if f.lower() == LOCATION_FIELD), None)
    if field is None:
        raise TerrainError(f"{label} tile index {path} has no '{LOCATION_FIELD}' field "
                           f"(fields: {', '.join(fields) or 'none'}); write it with "
                           f"gdaltindex")
    _meta, _fids, _geometry, (locations,) = pyogrio.raw.read(path, columns=[field],
                                                             read_geometry=False)
    if len(locations) == 0:
        raise TerrainError(f"{label} tile index {path} lists no tile")
    tiles: list[Path] = []
    for text in locations:
        tile = Path(str(text))
        tile = tile if tile.is_absolute() else path.parent / tile
        if not tile.is_file():
            raise TerrainError(f"{label} tile index {path}: its tile {tile} does not exist")
        tiles.append(tile)
    return tiles


@dataclass(frozen=True)
class _Header:
    path: Path
    width: int
    height: int
    transform: Affine
    crs: CRS | None
    dtype: str
    nodata: float | None
    scale: float
    offset: float
    unit: str


def _header(path: Path, label: str) -> _Header:
    try:
        with rasterio.open(path) as ds:
            if ds.count < 1:
                raise TerrainError(f"{label} tile {path} has no raster band")
            return _Header(path, ds.width, ds.height, ds.transform, ds.crs, ds.dtypes[0],
                           ds.nodata, float(ds.scales[0] if ds.scales else 1.0),
                           float(ds.offsets[0] if ds.offsets else 0.0),
                           str((ds.units[0] if ds.units else None) or ""))
    except (RasterioError, OSError) as exc:
        raise TerrainError(f"{label} tile {path} is not a readable raster: {exc}") from exc


def _reference(headers: list[_Header]) -> _Header:
    """The tile whose CRS, resolution, pixel-grid phase and scale most tiles share: the odd
    tile out is the one an error names, whatever its name's place in the order."""
    def key(h: _Header) -> tuple[object, ...]:
        res = h.transform.a
        return (str(h.crs), round(res, 9), round(h.transform.c % res, 6),
                round(h.transform.f % res, 6), h.scale, h.offset, h.unit)

    common, _count = Counter(key(h) for h in headers).most_common(1)[0]
    return next(h for h in headers if key(h) == common)


def _check_grid(h: _Header, first: _Header, label: str) -> None:
    """Refuse a tile that cannot sit on the first tile's grid, naming it."""
    t, t0 = h.transform, first.transform
    if t.b != 0.0 or t.d != 0.0 or t.a <= 0.0 or t.e >= 0.0:
        raise TerrainError(f"{label} tile {h.path}: transform {tuple(t)[:6]} is not north-up "
                           "with columns running east; a mosaic's tiles must be north-up")
    if not math.isclose(t.a, -t.e, rel_tol=1e-6):
        raise TerrainError(f"{label} tile {h.path}: non-square pixels {t.a} x {-t.e} (m)")
    if h.crs != first.crs:
        raise TerrainError(f"{label} tile {h.path}: CRS {h.crs} differs from the mosaic's "
                           f"{first.crs} (of {first.path.name}); reproject it first")
    if not math.isclose(t.a, t0.a, rel_tol=1e-6):
        raise TerrainError(f"{label} tile {h.path}: resolution {t.a:g} m differs from the "
                           f"mosaic's {t0.a:g} m (of {first.path.name}); resample it first")
    for axis, value, ref in (("x", t.c, t0.c), ("y", t.f, t0.f)):
        steps = (value - ref) / t0.a
        if abs(steps - round(steps)) > GRID_TOLERANCE_PX:
            raise TerrainError(f"{label} tile {h.path}: its {axis} edge {value:.6f} is off the "
                               f"mosaic's pixel grid (of {first.path.name}) by "
                               f"{(steps - round(steps)) * t0.a:.6f} m")
    if (h.scale, h.offset, h.unit) != (first.scale, first.offset, first.unit):
        raise TerrainError(f"{label} tile {h.path}: scale {h.scale:g}, offset {h.offset:g}, "
                           f"unit {h.unit!r} differ from the mosaic's {first.scale:g}, "
                           f"{first.offset:g}, {first.unit!r} (of {first.path.name})")


def _mosaic_nodata(headers: list[_Header], dtype: str) -> float | None:
    """The nodata value of the mosaic's band: the tiles' common one, else NaN for floats,
    else the integer type's lowest value (gaps must read as nodata)."""
    values = {h.nodata for h in headers if h.nodata is not None}
    if len(values) == 1 and not any(h.nodata is None for h in headers):
        return values.pop()
    if np.issubdtype(np.dtype(dtype), np.floating):
        return math.nan
    return float(np.iinfo(np.dtype(dtype)).min)


def vrt_xml(mosaic_tiles: list[Tile], crs: CRS | None, transform: Affine, width: int,
            height: int, dtype: str, nodata: float | None, scale: float, offset: float,
            unit: str) -> str:
    """VRT text reading ``mosaic_tiles`` as one band: each a ``ComplexSource`` placed at its
    offset (its own nodata cells transparent), cells no tile covers set to ``nodata``. Each
    source's size and type are written out, so GDAL opens a tile only when a read needs it."""
    root = ET.Element("VRTDataset", rasterXSize=str(width), rasterYSize=str(height))
    if crs is not None:
        ET.SubElement(root, "SRS").text = crs.to_wkt()
    ET.SubElement(root, "GeoTransform").text = ", ".join(
        repr(float(v)) for v in (transform.c, transform.a, 0.0, transform.f, 0.0, transform.e))
    gdal_type = rasterio.dtypes.typename_fwd[rasterio.dtypes.dtype_rev[dtype]]
    band = ET.SubElement(root, "VRTRasterBand", dataType=gdal_type, band="1")
    if nodata is not None:
        ET.SubElement(band, "NoDataValue").text = "nan" if math.isnan(nodata) else repr(nodata)
    if unit:
        ET.SubElement(band, "UnitType").text = unit
    ET.SubElement(band, "Offset").text = repr(offset)
    ET.SubElement(band, "Scale").text = repr(scale)
    for tile in mosaic_tiles:
        src = ET.SubElement(band, "ComplexSource")
        ET.SubElement(src, "SourceFilename", relativeToVRT="0").text = str(tile.path.resolve())
        ET.SubElement(src, "SourceBand").text = "1"
        ET.SubElement(src, "SourceProperties", RasterXSize=str(tile.width),
                      RasterYSize=str(tile.height),
                      DataType=rasterio.dtypes.typename_fwd[rasterio.dtypes.dtype_rev[
                          tile.dtype]])
        ET.SubElement(src, "SrcRect", xOff="0", yOff="0", xSize=str(tile.width),
                      ySize=str(tile.height))
        ET.SubElement(src, "DstRect", xOff=str(tile.col_off), yOff=str(tile.row_off),
                      xSize=str(tile.width), ySize=str(tile.height))
        if tile.nodata is not None:
            ET.SubElement(src, "NODATA").text = "nan" if math.isnan(tile.nodata) \
                else repr(tile.nodata)
    return ET.tostring(root, encoding="unicode")


def open_mosaic(source: str | os.PathLike[str], label: str = "raster") -> Mosaic:
    """The mosaic ``source`` names (see the module's docstring), from the tiles' headers.

    Raises :class:`~ompl_terrain.errors.TerrainError` naming the file at fault: an empty
    directory, a glob without a match, a VRT or tile index naming a missing file, a tile in
    another CRS, resolution or pixel grid, or two overlapping tiles with different values.
    """
    path = Path(source)
    headers = [_header(p, label) for p in tile_paths(source, label)]
    is_vrt = path.suffix.lower() == ".vrt" and not is_glob(source)
    # A VRT keeps its own grid (its extent, type, nodata); the tiles must lie on it.
    first = _header(path, label) if is_vrt else _reference(headers)
    for h in headers:
        _check_grid(h, first, label)
    res = first.transform.a
    if is_vrt:
        transform, width, height = first.transform, first.width, first.height
        dtype, nodata = first.dtype, first.nodata
    else:
        west = min(h.transform.c for h in headers)
        north = max(h.transform.f for h in headers)
        east = max(h.transform.c + h.width * res for h in headers)
        south = min(h.transform.f - h.height * res for h in headers)
        transform = Affine(res, 0.0, west, 0.0, -res, north)
        width, height = round((east - west) / res), round((north - south) / res)
        dtype = np.result_type(*(np.dtype(h.dtype) for h in headers)).name
        nodata = _mosaic_nodata(headers, dtype)
    tiles = tuple(Tile(h.path, h.width, h.height, round((h.transform.c - transform.c) / res),
                       round((transform.f - h.transform.f) / res), h.dtype, h.nodata)
                  for h in headers)
    _check_overlaps(tiles, label)
    vrt = str(path) if is_vrt else vrt_xml(list(tiles), first.crs, transform, width, height,
                                           dtype, nodata, first.scale, first.offset,
                                           first.unit)
    return Mosaic(path, tiles, first.crs, transform, width, height, dtype, nodata,
                  first.scale, first.offset, first.unit, vrt)


def _check_overlaps(tiles: tuple[Tile, ...], label: str) -> None:
    """Refuse two tiles that overlap with different values on a cell both hold (reading
    only the shared cells of each pair, at most a tile's worth)."""
    if len(tiles) < 2:
        return
    c0 = np.array([t.col_off for t in tiles])
    r0 = np.array([t.row_off for t in tiles])
    c1 = c0 + np.array([t.width for t in tiles])
    r1 = r0 + np.array([t.height for t in tiles])
    for i, a in enumerate(tiles[:-1]):
        j = np.arange(i + 1, len(tiles))
        hit = j[(c0[j] < c1[i]) & (c1[j] > c0[i]) & (r0[j] < r1[i]) & (r1[j] > r0[i])]
        for k in hit:
            _compare_overlap(a, tiles[int(k)], label)


def _compare_overlap(a: Tile, b: Tile, label: str) -> None:
    col0, row0 = max(a.col_off, b.col_off), max(a.row_off, b.row_off)
    col1 = min(a.col_off + a.width, b.col_off + b.width)
    row1 = min(a.row_off + a.height, b.row_off + b.height)
    values = []
    for tile in (a, b):
        window = Window(col0 - tile.col_off, row0 - tile.row_off, col1 - col0, row1 - row0)
        try:
            with rasterio.open(tile.path) as ds:
                values.append(ds.read(1, window=window, masked=True).astype(np.float64))
        except (RasterioError, OSError) as exc:
            raise TerrainError(f"{label} tile {tile.path}: cannot read it ({exc}); the file "
                               "may be truncated or damaged") from exc
    za, zb = values
    both = ~np.ma.getmaskarray(za) & ~np.ma.getmaskarray(zb)
    both &= np.isfinite(np.ma.getdata(za)) & np.isfinite(np.ma.getdata(zb))
    diff = np.where(both, np.abs(np.ma.getdata(za) - np.ma.getdata(zb)), 0.0)
    if diff.max(initial=0.0) > 0.0:
        r, c = np.unravel_index(int(np.argmax(diff)), diff.shape)
        raise TerrainError(
            f"{label} tiles {a.path} and {b.path} overlap with different values (by up to "
            f"{diff[r, c]:g} in the file's units, e.g. at mosaic cell row {row0 + r}, column "
            f"{col0 + c}); remove one or make them agree")
