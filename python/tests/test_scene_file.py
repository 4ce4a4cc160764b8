"""Scene files: errors carry file:line:column, warnings become Python warnings."""

import re
import warnings

import pytest

import glint

LOC = re.compile(r"^(?P<file>.+):(?P<line>\d+):(?P<col>\d+): ")


def write(tmp_path, text, name="bad.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_bad_value_raises_scene_error_with_position(tmp_path):
    p = write(tmp_path, '[camera]\neye = [0, 0, 0]\nlook_at = [1, 0, 0]\n\n[[shapes]]\ntype = "sphere"\ncenter = [0, 0, 5]\nradius = -2\n')
    with pytest.raises(glint.SceneError) as e:
        glint.load(p)
    msg = str(e.value)
    m = LOC.match(msg)
    assert m, msg
    assert m["file"].endswith("bad.toml")
    assert int(m["line"]) == 8 and e.value.line == 8 and e.value.column >= 1
    assert "shapes[0].radius" in msg and e.value.field == "shapes[0].radius"
    assert isinstance(e.value, ValueError)


def test_syntax_error_and_unknown_field(tmp_path):
    with pytest.raises(glint.SceneError, match=r"bad\.toml:3:1: TOML syntax error"):
        glint.load(write(tmp_path, "[camera]\neye = [0, 0,\n"))
    with pytest.raises(glint.SceneError, match=r"bad\.toml:\d+:\d+: .*colour"):
        glint.load(write(tmp_path, '[sky]\ntype = "constant"\ncolour = [1, 1, 1]\n'))


def test_garbage_never_crashes(tmp_path):
    for text in ["\x00\x01\x02", "[[[", "shapes = 3", "[render]\nspp = 1e99\n", '[materials.x]\ntype = 5\n']:
        with pytest.raises(glint.SceneError):
            glint.load(write(tmp_path, text))
    p = tmp_path / "bin.toml"
    p.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(glint.SceneError):
        glint.load(p)


def test_missing_file(tmp_path):
    with pytest.raises(glint.SceneError, match="cannot read the scene file") as e:
        glint.load(tmp_path / "nope.toml")
    assert e.value.line == 0


def test_warnings_surface_via_warnings_module(tmp_path):
    p = write(
        tmp_path,
        '[camera]\neye = [0, 0, 5]\nlook_at = [0, 0, 0]\n\n'
        '[materials.w]\ntype = "diffuse"\nalbedo = 0.5\n\n'
        '[[shapes]]\ntype = "mesh"\nmaterial = "w"\npositions = [[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0]]\n'
        'triangles = [[0, 1, 2], [0, 1, 3]]\n',
        name="warn.toml",
    )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        s = glint.load(p)
    assert s.object_count == 1
    msgs = [str(w.message) for w in caught if issubclass(w.category, glint.SceneWarning)]
    assert len(msgs) == 1 and LOC.match(msgs[0]) and "skipped 1 of 2 triangles" in msgs[0]


def test_loaded_settings_are_the_render_defaults(repo):
    s = glint.load(repo / "scenes" / "worked-example.toml")
    st = s.render_settings
    assert st["spp"] == 1 and st["integrator"] == "whitted"
    assert s.camera["width"] == 641 and s.camera["height"] == 361
    assert glint.render(s, width=65, height=37).shape == (37, 65, 3)
