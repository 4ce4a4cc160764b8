//! A file's cameras, by name and by index: `glint render --camera NAME|INDEX` (and the same
//! choice from Python, through [`SceneFile::select_camera`]) renders one of them instead of
//! the first.

use crate::scene_file::SceneFile;
use glint_core::camera::Camera;

/// One camera of a scene file, under the name the file gives it (a glTF camera node's
/// name, a Mitsuba sensor's `id`), else one that says where it is (`nodes[3]`, `sensor 2`);
/// `camera` for a format with one unnamed camera (glint TOML, pbrt), `default` for the
/// camera glint makes when the file has none.
#[derive(Clone, Debug, PartialEq)]
pub struct NamedCamera {
    pub name: String,
    pub camera: Camera,
}

impl NamedCamera {
    pub fn new(name: impl Into<String>, camera: Camera) -> NamedCamera {
        NamedCamera {
            name: name.into(),
            camera,
        }
    }
}

/// The index of camera `which` in `cameras`: a name (names win over indices), else an index
/// (0 is the first). Anything else is an error that lists the cameras.
pub fn pick(cameras: &[NamedCamera], which: &str) -> Result<usize, String> {
    let by_name = cameras.iter().position(|c| c.name == which);
    let by_index = || which.trim().parse::<usize>().ok().filter(|&i| i < cameras.len());
    by_name.or_else(by_index).ok_or_else(|| {
        format!(
            "no camera '{which}' in the scene; give a name or an index: {}",
            list(cameras)
        )
    })
}

/// The cameras as "0 'front', 1 'top'" (for messages).
pub fn list(cameras: &[NamedCamera]) -> String {
    if cameras.is_empty() {
        return "the scene lists no cameras".to_string();
    }
    let names: Vec<String> = cameras
        .iter()
        .enumerate()
        .map(|(i, c)| format!("{i} '{}'", c.name))
        .collect();
    names.join(", ")
}

impl SceneFile {
    /// Makes camera `which` the one rendered: a name in [`SceneFile::cameras`] (names win
    /// over indices), else an index into it (0 is the first, the one a file loads with).
    /// Anything else is an error that lists the cameras.
    pub fn select_camera(&mut self, which: &str) -> Result<(), String> {
        let i = pick(&self.cameras, which)?;
        self.camera = self.cameras[i].camera;
        Ok(())
    }

    /// The cameras as "0 'front', 1 'top'" (for messages).
    pub fn camera_list(&self) -> String {
        list(&self.cameras)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn two_cameras() -> SceneFile {
        let mut sf =
            crate::scene_file::parse_scene("[camera]\neye = [0, 0, 5]\nlook_at = [0, 0, 0]\n", "s.toml").unwrap();
        let top = Camera::new(Vec3::new(0.0, 5.0, 0.0), Vec3::ZERO, Vec3::Z, 40.0, 32, 16).unwrap();
        sf.cameras.push(NamedCamera::new("top", top));
        sf
    }

    #[test]
    fn toml_has_one_camera_named_camera() {
        let sf = crate::scene_file::parse_scene("[camera]\neye = [0, 0, 5]\nlook_at = [0, 0, 0]\n", "s.toml").unwrap();
        assert_eq!(sf.cameras, vec![NamedCamera::new("camera", sf.camera)]);
    }

    #[test]
    fn selects_by_name_or_index_and_lists_the_cameras_otherwise() {
        let mut sf = two_cameras();
        let first = sf.camera;
        sf.select_camera("top").unwrap();
        assert_eq!(sf.camera.eye, Vec3::new(0.0, 5.0, 0.0));
        assert_eq!(
            (sf.camera.width, sf.camera.height),
            (32, 16),
            "the camera's own image size"
        );
        sf.select_camera("0").unwrap();
        assert_eq!(sf.camera, first);
        sf.select_camera("1").unwrap();
        assert_eq!(sf.camera.eye, Vec3::new(0.0, 5.0, 0.0));
        for bad in ["2", "side", "-1", ""] {
            let e = sf.select_camera(bad).unwrap_err();
            assert_eq!(
                e,
                format!("no camera '{bad}' in the scene; give a name or an index: 0 'camera', 1 'top'")
            );
        }
    }
}
