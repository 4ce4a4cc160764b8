"""glint.load(path, camera=...) and glint.render(scene, camera=...) pick one of a file's cameras;
scene.cameras lists them."""

import pytest

import glint

TWO_SENSORS = """<scene version="3.0.0"><integrator type="path"/>
<sensor type="perspective" id="front"><float name="fov" value="40"/>
    <transform name="to_world"><lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform>
    <film type="hdrfilm"><integer name="width" value="40"/><integer name="height" value="20"/></film></sensor>
<sensor type="perspective" id="top"><float name="fov" value="60"/>
    <transform name="to_world"><lookat origin="0, 10, 0" target="0, 0, 0" up="0, 0, 1"/></transform>
    <film type="hdrfilm"><integer name="width" value="30"/><integer name="height" value="30"/></film></sensor>
<shape type="sphere"/></scene>
"""


@pytest.fixture
def two_sensors(tmp_path):
    p = tmp_path / "two.xml"
    p.write_text(TWO_SENSORS)
    return p


def test_cameras_lists_the_files_cameras_and_the_first_is_loaded(two_sensors):
    scene = glint.load(two_sensors)
    assert scene.cameras == ["front", "top"]
    cam = scene.camera
    assert tuple(cam["eye"]) == pytest.approx((0, 0, 5))
    assert (cam["width"], cam["height"]) == (40, 20)


@pytest.mark.parametrize("which", ["top", 1, "1"])
def test_camera_by_name_or_index(two_sensors, which):
    cam = glint.load(two_sensors, camera=which).camera
    assert tuple(cam["eye"]) == pytest.approx((0, 10, 0))
    assert (cam["width"], cam["height"]) == (30, 30), "the sensor's own film"


def test_an_unknown_camera_raises_with_the_list(two_sensors):
    with pytest.raises(glint.SceneError) as e:
        glint.load(two_sensors, camera="side")
    assert "no camera 'side' in the scene; give a name or an index: 0 'front', 1 'top'" in str(e.value)
    assert e.value.file == str(two_sensors)
    with pytest.raises(ValueError, match="0 'front', 1 'top'"):
        glint.load(two_sensors, camera=2)


def test_select_camera_switches_a_loaded_scene(two_sensors):
    scene = glint.load(two_sensors)
    scene.select_camera("top")
    assert tuple(scene.camera["eye"]) == pytest.approx((0, 10, 0))
    assert glint.render(scene, spp=1, progress=False).shape == (30, 30, 3)
    scene.select_camera(0)
    assert tuple(scene.camera["eye"]) == pytest.approx((0, 0, 5))
    with pytest.raises(glint.SceneError, match="the scene lists no cameras"):
        glint.Scene().select_camera(0)


@pytest.mark.parametrize("which", ["top", 1])
def test_render_picks_a_camera_and_leaves_the_scenes_own(two_sensors, which):
    scene = glint.load(two_sensors)
    top = glint.render(scene, spp=1, seed=3, progress=False, camera=which)
    assert top.shape == (30, 30, 3), "the top sensor's own film"
    assert tuple(scene.camera["eye"]) == pytest.approx((0, 0, 5)), "the scene keeps its camera"
    # The same floats as a scene loaded with that camera (and as `glint render --camera`).
    loaded = glint.render(glint.load(two_sensors, camera="top"), spp=1, seed=3, progress=False)
    assert (top == loaded).all()
    assert glint.render(scene, spp=1, progress=False).shape == (20, 40, 3)


def test_render_with_an_unknown_camera_raises_with_the_list(two_sensors):
    scene = glint.load(two_sensors)
    with pytest.raises(glint.SceneError, match="no camera 'side' in the scene; give a name or an index: 0 'front', 1 'top'"):
        glint.render(scene, spp=1, progress=False, camera="side")
    with pytest.raises(glint.SceneError, match="the scene lists no cameras"):
        built = glint.Scene()
        built.set_camera((0, 0, 5), (0, 0, 0))
        glint.render(built, spp=1, progress=False, camera=0)
