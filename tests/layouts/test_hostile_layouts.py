"""Hostile and careless floorplans and tasks (issue 20): one-line refusals naming file, item and
field, never a traceback, a hang or a silently accepted bad value."""

from __future__ import annotations

import copy
import json
import zipfile

import pytest

from snap_behav.catalog import load_layout_file
from snap_behav.cli import main
from snap_behav.errors import LayoutError
from snap_behav.layouts.ascii import load_ascii, parse_ascii
from snap_behav.layouts.geojson import load_geojson, parse_geojson
from snap_behav.layouts.tasks import load_tasks, parse_tasks
from tests.layouts.test_ascii_layout import MAP
from tests.layouts.test_geojson_layout import imdf_sample, two_rooms


def _one_line(exc) -> str:
    text = str(exc.value)
    assert "\n" not in text, text
    return text


@pytest.mark.parametrize("front,expect", [
    ("cell_size: .inf", "field 'cell_size': expected a finite number"),
    ("cell_size: 1.0e+308", "field 'cell_size': expected a finite number >= 0.001 and <= 10000"),
    ("cell_size: 1.0e-300", "field 'cell_size': expected a finite number >= 0.001"),
    ("cell_size: big", "field 'cell_size': does not match the ascii-layout schema"),
    ("colour: red", "field '(top level)': does not match the ascii-layout schema: Additional "
                    "properties are not allowed ('colour'"),
    ("name: x/../../../../elsewhere/ESCAPED", "holds '/'"),
])
def test_bad_ascii_front_matter(front, expect):
    text = MAP.replace("name: tiny", f"name: tiny\n{front}") if not front.startswith(
        "name:") else MAP.replace("name: tiny", front)
    with pytest.raises(LayoutError) as exc:
        parse_ascii(text, source="tiny.txt")
    assert expect in _one_line(exc)


@pytest.mark.parametrize("legend,expect", [
    ("  D: {role: door, name: gate, open: maybe}", "legend/D/open"),
    ("  D: {role: door, name: gate, colour: red}", "legend/D"),
    ("  D: {role: region, name: R}\n  S: {role: region, name: R}", "region name 'R' is given to"),
])
def test_bad_legends_are_refused(legend, expect):
    text = MAP.replace("  D: {role: door, name: gate, open: false}", legend)
    if "region" in legend:
        text = text.replace("  S: {role: start, name: S1}\n", "")
    with pytest.raises(LayoutError) as exc:
        parse_ascii(text, source="tiny.txt")
    assert expect in _one_line(exc)


def test_a_huge_ascii_grid_is_refused_before_any_geometry(tmp_path):
    p = tmp_path / "big.txt"
    p.write_text(("." * 2500 + "\n") * 2000)
    with pytest.raises(LayoutError, match="2500 x 2000 = 5000000 cells; at most 4000000"):
        load_ascii(p)


def test_undecodable_and_bomb_files(tmp_path):
    p = tmp_path / "plan.txt"
    p.write_bytes(MAP.replace("tiny", "t\xe9").encode("latin-1"))
    with pytest.raises(LayoutError, match=r"plan.txt: byte \d+ \(line 2\) is not valid UTF-8"):
        load_ascii(p)
    laughs = "---\nname: tiny\nmetadata:\n  a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"  {c}: &{c} [*{p_}, *{p_}, *{p_}, *{p_}, *{p_}, *{p_}, *{p_}, *{p_}, *{p_}]\n"
        for p_, c in zip("abcdefgh", "bcdefghi", strict=True)) + "---\n#.#\n"
    with pytest.raises(LayoutError, match="YAML aliases"):
        parse_ascii(laughs, source="laughs.txt")


def _tasks(lay, **task):
    base = {"id": "T1", "start": "S1", "goal": "goal"}
    return parse_tasks({"tasks": [{**base, **task}]}, lay, "tasks.yaml")


@pytest.mark.parametrize("task,expect", [
    ({"goal_radius": -1}, "task T1: field 'goal_radius'"),
    ({"goal_radius": float("nan")}, "task T1: field 'goal_radius'"),
    ({"time_limit": 0}, "task T1: field 'time_limit'"),
    ({"time_limit": float("inf")}, "task T1: field 'time_limit'"),
    ({"doors_closed": ["gate"], "doors_opened": ["gate"]}, "door 'gate' is both closed and "
                                                           "opened"),
    ({"start": [1e308, 2.0]}, "task T1: field 'start'"),
    ({"colour": "red"}, "Additional properties are not allowed ('colour'"),
])
def test_bad_task_values(task, expect):
    lay = parse_ascii(MAP, source="tiny.txt")
    with pytest.raises(LayoutError) as exc:
        _tasks(lay, **task)
    assert expect in _one_line(exc)


@pytest.mark.parametrize("doc,expect", [
    ({"defaults": [1, 2], "tasks": []}, "field 'defaults'"),
    ({"tasks": [], "extra": 1}, "Additional properties are not allowed ('extra'"),
])
def test_bad_tasks_documents(doc, expect):
    lay = parse_ascii(MAP, source="tiny.txt")
    with pytest.raises(LayoutError) as exc:
        parse_tasks(doc, lay, "tasks.yaml")
    assert expect in _one_line(exc)


def test_tasks_files_latin1_and_billion_laughs(tmp_path):
    lay = parse_ascii(MAP, source="tiny.txt")
    p = tmp_path / "tasks.yaml"
    p.write_bytes("tasks:\n- {id: T1, start: S1, goal: goal, description: caf\xe9}\n"
                  .encode("latin-1"))
    with pytest.raises(LayoutError, match="tasks.yaml: byte .* is not valid UTF-8"):
        load_tasks(p, lay)
    p.write_text("a: &a [x, x]\ntasks:\n- {id: T1, start: S1, goal: goal, description: *a}\n")
    with pytest.raises(LayoutError, match="YAML aliases"):
        load_tasks(p, lay)


@pytest.mark.parametrize("change,expect", [
    (lambda d: d["features"][0].update(properties=[1, 2]), "feature 1: field 'properties': "
                                                           "expected an object"),
    (lambda d: d["features"][0].update(feature_type=["unit"]), "field 'feature_type': expected "
                                                               "an IMDF feature type name"),
    (lambda d: d["features"][0]["geometry"]["coordinates"][0][1].__setitem__(0, 1e308),
     "expected a position [x, y] of two finite numbers of at most"),
    (lambda d: d["features"][0]["geometry"]["coordinates"][0][1].__setitem__(0, 1e9),
     "expected a position"),
    (lambda d: d["features"].append(d["features"][5]), "region name 'east_room' is used twice"),
    (lambda d: d["properties"].update(name="../../x"), "holds '/'"),
])
def test_bad_geojson(change, expect):
    doc = copy.deepcopy(two_rooms())
    change(doc)
    with pytest.raises(LayoutError) as exc:
        parse_geojson(doc, source="plan.geojson")
    assert expect in _one_line(exc)


def test_geojson_extent_and_parameters():
    doc = two_rooms()
    for kw, expect in (({"door_depth": float("nan")}, "field 'door_depth'"),
                       ({"wall_thickness": -0.3}, "field 'wall_thickness'")):
        with pytest.raises(LayoutError) as exc:
            parse_geojson(doc, source="plan.geojson", **kw)
        assert expect in _one_line(exc)
    big = copy.deepcopy(doc)
    big["features"][0]["geometry"]["coordinates"][0] = [[0, 0], [1e6, 0], [1e6, 4], [0, 4],
                                                        [0, 0]]
    with pytest.raises(LayoutError, match="spans 1e\\+06 x 4 m; at most 20000 m"):
        parse_geojson(big, source="plan.geojson")


def test_imdf_lonlat_out_of_range_or_given_as_metres():
    doc = imdf_sample()
    doc["features"][0]["geometry"]["coordinates"][0][1][0] = 500.0
    with pytest.raises(LayoutError, match="expected longitudes within"):
        parse_geojson(doc, source="venue.geojson")
    tiny = imdf_sample()  # metres written where lon/lat belong: a plan a few cm across
    for f in tiny["features"]:
        g = f["geometry"]

        def scale(c):
            return [scale(x) for x in c] if isinstance(c[0], list) else [c[0] * 1e-7,
                                                                           c[1] * 1e-7]
        g["coordinates"] = scale(g["coordinates"])
    with pytest.raises(LayoutError, match="expected at least 1 m a side"):
        parse_geojson(tiny, source="venue.geojson")


def test_imdf_zip_bombs_bad_crcs_duplicates_and_bad_bytes(tmp_path):
    feats = imdf_sample()["features"]
    unit = json.dumps({"type": "FeatureCollection", "features": feats})
    bomb = tmp_path / "bomb.zip"
    with zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("unit.geojson", unit + " " * (300 << 20))
    with pytest.raises(LayoutError, match="inflates to"):
        load_layout_file(bomb)
    dup = tmp_path / "dup.zip"
    with zipfile.ZipFile(dup, "w") as z:
        z.writestr("a/unit.geojson", unit)
        z.writestr("b/unit.geojson", unit)
    with pytest.raises(LayoutError, match="two members are named unit.geojson"):
        load_layout_file(dup)
    latin = tmp_path / "latin.zip"
    with zipfile.ZipFile(latin, "w") as z:
        z.writestr("unit.geojson", unit.replace("shop_a", "caf\xe9").encode("latin-1"))
    with pytest.raises(LayoutError, match=r"latin.zip/unit.geojson: byte \d+ .* not valid UTF-8"):
        load_layout_file(latin)
    crc = tmp_path / "crc.zip"
    with zipfile.ZipFile(crc, "w") as z:
        z.writestr("unit.geojson", unit)
    data = bytearray(crc.read_bytes())
    at = data.index(b'"FeatureCollection"')
    data[at + 1] ^= 0x01  # flip one byte of the stored member: its CRC no longer matches
    crc.write_bytes(bytes(data))
    with pytest.raises(LayoutError, match="not a readable zip archive"):
        load_layout_file(crc)
    deep = tmp_path / "deep.geojson"
    deep.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(LayoutError, match="nested deeper"):
        load_geojson(deep)


def test_mesh_with_non_finite_or_huge_vertices(tmp_path):
    pytest.importorskip("trimesh")
    for value in ("nan", "1e300"):
        p = tmp_path / f"m{value}.obj"
        p.write_text(f"v 0 0 0\nv 10 0 0\nv 0 10 {value}\nv 0 0 3\nf 1 2 3\nf 1 2 4\n")
        with pytest.raises(LayoutError) as exc:
            load_layout_file(p)
        assert f"vertex 3: field 'coordinates': vertex 3 is [0.0, 10.0, {float(value)!r}]" in \
            _one_line(exc)


def test_cli_internal_errors_are_one_line_exit_2(monkeypatch, capsys):
    """Bad input exits 1; anything else is a bug: one line naming the command, exit 2, the
    traceback only with --debug; a RuntimeWarning prints nothing before the line."""
    import warnings

    import snap_behav.cli as cli

    def boom(args):
        warnings.warn("invalid value encountered", RuntimeWarning, stacklevel=1)
        raise ZeroDivisionError("x\ny")

    monkeypatch.setattr(cli, "_run", boom)
    assert main(["compare", "--layout", "deepmind"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("internal error in snap-behav compare: ZeroDivisionError: x y;")
    assert err.count("\n") == 1 and "Traceback" not in err and "Warning" not in err
    assert main(["compare", "--debug"]) == 2
    assert "Traceback" in capsys.readouterr().err

    def refuse(args):
        raise LayoutError("multi\nline", source="plan.txt")

    monkeypatch.setattr(cli, "_run", refuse)
    assert main(["layouts"]) == 1
    assert capsys.readouterr().err == "error: plan.txt: multi line\n"
