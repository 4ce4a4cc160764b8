"""Scenes as Python data: glint.load_dict, Scene.add, glint.material, thin-lens cameras."""

import numpy as np
import pytest

import glint

CAMERA = {"eye": [0, 1, 5], "look_at": [0, 1, 0], "fov": 40}
RENDER = {"width": 32, "height": 24, "spp": 2, "integrator": "path"}


def wall_scene(material, **extra):
    return {
        "camera": CAMERA,
        "render": RENDER,
        "materials": {"wall": material},
        "shapes": [{"type": "quad", "corner": [-3, -2, -1], "u": [6, 0, 0], "v": [0, 6, 0], "material": "wall"}],
        "lights": [{"type": "point", "position": [0, 1, 4], "intensity": 20}],
        **extra,
    }


def test_load_dict_is_the_toml_format(repo, tmp_path):
    d = wall_scene({"type": "diffuse", "albedo": [0.2, 0.4, 0.6]})
    s = glint.load_dict(d)
    assert s.camera["width"] == 32 and s.render_settings["integrator"] == "path"
    toml = tmp_path / "same.toml"
    toml.write_text(
        '[camera]\neye = [0, 1, 5]\nlook_at = [0, 1, 0]\nfov = 40\n'
        '[render]\nwidth = 32\nheight = 24\nspp = 2\nintegrator = "path"\n'
        '[materials.wall]\ntype = "diffuse"\nalbedo = [0.2, 0.4, 0.6]\n'
        '[[shapes]]\ntype = "quad"\ncorner = [-3, -2, -1]\nu = [6, 0, 0]\nv = [0, 6, 0]\nmaterial = "wall"\n'
        '[[lights]]\ntype = "point"\nposition = [0, 1, 4]\nintensity = 20\n'
    )
    np.testing.assert_array_equal(glint.render(s, progress=False), glint.render(glint.load(toml), progress=False))


def test_dict_errors_name_the_key_path():
    d = wall_scene({"type": "diffuse", "albedo": [0.2, 0.4, 0.6]})
    d["shapes"].append({"type": "sphere", "center": [0, 0, 0], "radius": -1})
    with pytest.raises(glint.SceneError) as e:
        glint.load_dict(d)
    assert e.value.field == "shapes[1].radius" and e.value.line == 0
    assert str(e.value).startswith("<dict>: shapes[1].radius: ")
    with pytest.raises(glint.SceneError, match="camera.eye"):
        glint.load_dict({"camera": {"eye": None, "look_at": [0, 0, 0]}})
    with pytest.raises(glint.SceneError, match="colour"):
        glint.load_dict({"sky": {"type": "constant", "colour": 1}})
    with pytest.raises(TypeError):
        glint.load_dict([1, 2])


@pytest.mark.parametrize(
    "material, kind",
    [
        ({"type": "conductor", "metal": "gold", "roughness": 0.2}, "conductor"),
        ({"type": "conductor", "eta": [0.2, 0.9, 1.1], "k": [3.9, 2.4, 2.2], "roughness": 0.3}, "conductor"),
        ({"type": "glass", "ior": 1.5, "roughness": 0.3}, "rough-glass"),
        ({"type": "plastic", "albedo": [0.7, 0.1, 0.1], "roughness": 0.1}, "plastic"),
        ({"type": "metal-rough", "base_color": [0.9, 0.6, 0.2], "metallic": 1.0, "roughness": 0.4}, "metal-rough"),
        ({"type": "diffuse", "checker": {"a": 0.9, "b": 0.1, "scale": 0.5}}, "diffuse"),
    ],
)
def test_every_material_from_code(material, kind):
    m = glint.material(material)
    assert m.kind == kind
    s = glint.Scene()
    s.add_quad((-3, -2, -1), (6, 0, 0), (0, 6, 0), m)
    s.add_point_light((0, 1, 4), 20)
    s.set_camera((0, 1, 5), (0, 1, 0), width=16, height=12)
    img = glint.render(s, integrator="path", spp=2, progress=False)
    assert np.isfinite(img).all() and img.mean() > 0
    with pytest.raises(glint.SceneError, match="materials.m"):
        glint.material(type="conductor", metal="unobtainium")


def test_numpy_texture_reaches_the_albedo():
    tex = np.zeros((4, 4, 3), np.float32)
    tex[...] = (0.25, 0.5, 0.75)
    s = glint.load_dict(wall_scene({"type": "plastic", "albedo": tex}))
    r = glint.render(s, aux=True, progress=False)
    centre = r.albedo[12, 16]
    assert np.allclose(centre, (0.25, 0.5, 0.75), atol=1e-3), centre


def test_add_lights_instances_and_sky():
    s = glint.Scene()
    ids = s.add({
        "meshes": {"tri": {"positions": np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]]), "triangles": [[0, 1, 2]]}},
        "materials": {"red": {"type": "diffuse", "albedo": [1, 0, 0]}},
        "shapes": [
            {"type": "mesh", "mesh": "tri", "material": "red"},
            {"type": "mesh", "mesh": "tri", "material": "red", "transform": {"translate": [3, 0, 0]}},
        ],
        "lights": [
            {"type": "spot", "position": [0, 3, 3], "look_at": [0, 0, 0], "intensity": 10},
            {"type": "directional", "direction": [0, -1, 0], "irradiance": 1},
            {"type": "quad", "corner": [-1, 4, -1], "u": [2, 0, 0], "v": [0, 0, 2], "radiance": 5},
        ],
        "sky": {"type": "gradient", "horizon": 1, "zenith": [0.2, 0.4, 0.9], "ground": 0.1},
    })
    assert len(ids) == 3 and s.light_count == 3 and s.sky[0] == "gradient"
    hits = s.intersect([[0.2, 0.2, 1], [3.2, 0.2, 1]], [[0, 0, -1], [0, 0, -1]])
    assert list(hits.instance_id) == ids[:2]
    s.set_camera((1.5, 0.5, 4), (1.5, 0.5, 0), width=24, height=12, aperture=0.05, focus_distance=4)
    assert s.camera["aperture"] == pytest.approx(0.05) and s.camera["focus_distance"] == pytest.approx(4)
    img = glint.render(s, integrator="path", spp=2, progress=False)
    assert img[..., 0].max() > img[..., 2].max() * 0.5 and np.isfinite(img).all()


def test_environment_map_from_code(repo):
    s = glint.Scene()
    s.add({"sky": {"type": "envmap", "file": str(repo / "scenes" / "assets" / "esplanade-64x32.pfm")}})
    assert s.sky[0] == "envmap"
    s.add_sphere((0, 0, 0), 1.0, glint.material(type="conductor", metal="silver"))
    s.set_camera((0, 0, 4), (0, 0, 0), width=16, height=16)
    assert glint.render(s, integrator="path", spp=2, progress=False).mean() > 0


def test_emission_on_a_mesh_lights_the_floor():
    s = glint.Scene()
    floor = s.add_plane((0, 0, 0), (0, 1, 0), glint.diffuse(0.8))
    ids = s.add({
        "meshes": {"panel": {"positions": [[-1, 2, -1], [1, 2, -1], [1, 2, 1], [-1, 2, 1]],
                             "triangles": [[0, 1, 2], [0, 2, 3]]}},  # facing down
        "materials": {"lamp": {"type": "diffuse", "albedo": 0.5}},
        "shapes": [{"type": "mesh", "mesh": "panel", "material": "lamp", "emission": 5.0}],
    })
    assert s.light_count == 1 and ids == [floor + 1]
    s.set_camera((0, 1, 5), (0, 0, 0), width=24, height=16)
    img = glint.render(s, integrator="path", spp=4, progress=False)
    assert img[12, 12].mean() > 0.1  # the floor under the panel is lit
    s2 = glint.Scene()
    s2.add_plane((0, 0, 0), (0, 1, 0), glint.diffuse(0.8))
    s2.set_camera((0, 1, 5), (0, 0, 0), width=24, height=16)
    assert glint.render(s2, integrator="path", spp=4, progress=False)[12, 12].max() == 0


def test_fragments_may_use_the_scenes_materials(repo):
    s = glint.load(repo / "scenes" / "cornell.toml")
    name = s.material_names[0]
    before = len(s.material_names)
    (ball,) = s.add({"shapes": [{"type": "sphere", "center": [0, 0, 0], "radius": 0.1, "material": name}]})
    assert len(s.material_names) == before  # the scene's material, not a copy
    with pytest.raises(glint.SceneError, match="nosuch"):
        s.add({"shapes": [{"type": "sphere", "center": [0, 0, 0], "radius": 0.1, "material": "nosuch"}]})
    assert s.object_names[ball] and s.object_count == ball + 1


def test_instances_spot_lights_and_environment_maps_from_code(repo):
    from conftest import uv_sphere

    s = glint.Scene()
    v, f = uv_sphere(rings=8, segments=16)
    ball = s.add_mesh(v, f, glint.diffuse(0.5))
    m = np.eye(4)
    m[:3, :3] *= 0.5
    m[:3, 3] = (3, 0, 0)
    copy = s.add_instance(ball, m)
    h = s.intersect([[3, 0, 5], [3, 0.7, 5]], [[0, 0, -1], [0, 0, -1]])
    assert h.instance_id[0] == copy and not h.hit[1]  # half the size, three to the right
    assert h.t[0] == pytest.approx(4.5, abs=0.02)
    with pytest.raises(ValueError, match="last row"):
        s.add_instance(ball, np.ones((4, 4)))
    spot = s.add_spot_light((0, 3, 0), (0, 0, 0), 20, cone_angle=20, name="spot")
    assert spot == s.light_count - 1
    s.set_environment(repo / "scenes" / "assets" / "esplanade-64x32.pfm", scale=2)
    assert s.sky[0] == "envmap"
    s.set_camera((1.5, 0, 8), (1.5, 0, 0), width=24, height=12)
    assert glint.render(s, integrator="path", spp=2, progress=False).mean() > 0
