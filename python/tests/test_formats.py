"""glint.load reads every format the CLI reads; glint.convert writes glint TOML."""

import base64
import json
import struct
import warnings

import numpy as np
import pytest

import glint


def quad_obj(tmp_path):
    p = tmp_path / "quad.obj"
    p.write_text("v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nf 1 2 3\nf 1 3 4\n")
    return p


def triangle_gltf(tmp_path):
    pos = struct.pack("<9f", -1, -1, 0, 1, -1, 0, 0, 1, 0)
    idx = struct.pack("<3H", 0, 1, 2) + b"\0\0"
    buf = pos + idx
    doc = {
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "buffers": [{"byteLength": len(buf),
                     "uri": "data:application/octet-stream;base64," + base64.b64encode(buf).decode()}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36},
                        {"buffer": 0, "byteOffset": 36, "byteLength": 6}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
             "min": [-1, -1, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"},
        ],
    }
    p = tmp_path / "tri.gltf"
    p.write_text(json.dumps(doc))
    return p


@pytest.mark.parametrize("make", [quad_obj, triangle_gltf])
def test_obj_and_gltf_load_and_render_as_the_cli_does(tmp_path, make):
    from test_cli_parity import cli_render

    path = make(tmp_path)
    s = glint.load(path)
    assert s.object_count >= 1 and s.camera is not None
    img = glint.render(s, integrator="path", spp=1, width=24, progress=False)
    assert np.isfinite(img).all() and img.max() > 0
    cli = cli_render(path, tmp_path / "cli.exr", "--integrator", "path", "--spp", "1", "--width", "24")
    np.testing.assert_array_equal(img * 2.0 ** s.render_settings["exposure"], cli)
    hits = s.intersect([[0, -0.5, 5]], [[0, 0, -1]])
    assert hits.hit[0]


def test_pbrt_errors_carry_the_position(tmp_path):
    p = tmp_path / "bad.pbrt"
    p.write_text('WorldBegin\nShape "sphere" "float radius" [ "x" ]\n')
    with pytest.raises(glint.SceneError) as e:
        glint.load(p)
    assert e.value.file.endswith("bad.pbrt") and e.value.line == 2 and e.value.column >= 1
    assert f":{e.value.line}:{e.value.column}:" in str(e.value)


def test_xml_errors_carry_the_position(tmp_path):
    p = tmp_path / "bad.xml"
    p.write_text('<scene version="3.0.0">\n  <shape type="sphere">\n    <float name="radius" value="big"/>\n'
                 '  </shape>\n</scene>\n')
    with pytest.raises(glint.SceneError) as e:
        glint.load(p)
    assert e.value.line == 3 and "bad.xml:3:" in str(e.value)


def test_unknown_extension_is_a_scene_error(tmp_path):
    p = tmp_path / "scene.blend"
    p.write_bytes(b"BLENDER")
    with pytest.raises(glint.SceneError, match="scene.blend"):
        glint.load(p)


def test_loader_warnings_are_scene_warnings(repo, tmp_path):
    # A PLY with a zero-area triangle: loaded, with a warning as the CLI prints it.
    p = tmp_path / "w.ply"
    p.write_text("ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
                 "property float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n"
                 "0 0 0\n1 0 0\n0 1 0\n2 0 0\n3 0 1 2\n3 0 1 3\n")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        s = glint.load(p)
    assert s.object_count >= 1
    assert any(issubclass(w.category, glint.SceneWarning) and "w.ply" in str(w.message) for w in caught)


def test_convert_round_trips(repo, tmp_path):
    out = tmp_path / "cornell.toml"
    notes = glint.convert(repo / "scenes" / "cornell.pbrt", out)
    assert isinstance(notes, list) and out.is_file()
    a = glint.render(glint.load(repo / "scenes" / "cornell.pbrt"), integrator="path", spp=1, width=24, progress=False)
    b = glint.render(glint.load(out), integrator="path", spp=1, width=24, progress=False)
    assert a.shape == b.shape and abs(float(a.mean()) - float(b.mean())) < 0.05 * float(a.mean()) + 1e-3
    with pytest.raises(ValueError, match="must be a .toml file"):
        glint.convert(repo / "scenes" / "cornell.pbrt", tmp_path / "x.obj")
