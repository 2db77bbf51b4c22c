//! `Pose`, `View` and `Observation`, with their images as NumPy arrays.
//!
//! An observation's images stay owned by Rust (the agent reads them there, with no copy); a
//! view's `rgb`, `depth` and `semantic` arrays are made on first access, one `memcpy` each,
//! cached, and read-only (they are a view of what the agent sees, so writing to them would be a
//! lie). Colour is shaded only when first read (the oracle never reads it). Arrays given to
//! `Observation(...)` are copied once into Rust-owned images.

use std::sync::Arc;

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple};
use rememnav_geometry::{
    AgentPose, CameraIntrinsics, CameraMount, DepthImage, ImageBuf, LazyRgbImage, Observation,
    Point3, PrivilegedObservation, SemanticImage, ViewLabel, ViewObservation,
};

use crate::errors::geometry_error;

/// An agent pose: the base's position on the floor (metres, world frame, Z up) and its heading
/// `yaw_rad`, counter-clockwise from +X.
#[pyclass(module = "rememnav._native", name = "Pose", frozen, eq, from_py_object)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PyPose {
    pub(crate) pose: AgentPose,
}

#[pymethods]
impl PyPose {
    #[new]
    #[pyo3(signature = (x, y, yaw_rad, z = 0.0))]
    fn new(x: f64, y: f64, yaw_rad: f64, z: f64) -> PyResult<Self> {
        let pose = AgentPose::new(Point3::new(x, y, z), yaw_rad).map_err(|e| geometry_error(&e))?;
        Ok(Self { pose })
    }

    /// A pose from a Habitat agent state: position `[x, y, z]` (Y up) and a yaw-only rotation
    /// quaternion `[x, y, z, w]` (as `agent.get_state()`'s, converted with
    /// `quaternion.as_float_array` and reordered to x, y, z, w).
    #[staticmethod]
    fn from_habitat(position: [f64; 3], rotation: [f64; 4]) -> PyResult<Self> {
        let pose = AgentPose::from_habitat(position, rotation).map_err(|e| geometry_error(&e))?;
        Ok(Self { pose })
    }

    /// This pose as a Habitat agent state: `(position [x, y, z], rotation [x, y, z, w])`.
    fn to_habitat(&self) -> ([f64; 3], [f64; 4]) {
        self.pose.to_habitat()
    }

    /// X in metres.
    #[getter]
    fn x(&self) -> f64 {
        self.pose.position.x
    }

    /// Y in metres.
    #[getter]
    fn y(&self) -> f64 {
        self.pose.position.y
    }

    /// Z in metres (0 on the floor of a single-floor scene).
    #[getter]
    fn z(&self) -> f64 {
        self.pose.position.z
    }

    /// Heading in radians, counter-clockwise from +X, in (−π, π].
    #[getter]
    fn yaw_rad(&self) -> f64 {
        self.pose.yaw_rad
    }

    fn __repr__(&self) -> String {
        let p = &self.pose;
        format!(
            "Pose(x={:?}, y={:?}, yaw_rad={:?}, z={:?})",
            p.position.x, p.position.y, p.yaw_rad, p.position.z
        )
    }
}

/// Where a view's images live.
enum ViewImages {
    /// View `index` of an observation.
    Observation(Arc<Observation>, usize),
    /// A single render.
    Render(rememnav_sim::render::LazyViewRender),
}

/// One view α of an observation or a render: colour, z-depth and (with the privileged channel)
/// instance ids, each an H×W NumPy array made on first access.
#[pyclass(module = "rememnav._native", name = "View", frozen)]
pub(crate) struct PyView {
    label: ViewLabel,
    images: ViewImages,
    rgb: PyOnceLock<Py<PyAny>>,
    depth: PyOnceLock<Py<PyAny>>,
    semantic: PyOnceLock<Py<PyAny>>,
}

impl PyView {
    fn new(label: ViewLabel, images: ViewImages) -> Self {
        Self {
            label,
            images,
            rgb: PyOnceLock::new(),
            depth: PyOnceLock::new(),
            semantic: PyOnceLock::new(),
        }
    }

    /// A single render of view `label`.
    pub(crate) fn rendered(label: ViewLabel, render: rememnav_sim::render::LazyViewRender) -> Self {
        Self::new(label, ViewImages::Render(render))
    }

    fn rgb_image(&self) -> &LazyRgbImage {
        match &self.images {
            ViewImages::Observation(obs, i) => &obs.views[*i].rgb,
            ViewImages::Render(r) => &r.rgb,
        }
    }

    fn depth_image(&self) -> &DepthImage {
        match &self.images {
            ViewImages::Observation(obs, i) => &obs.views[*i].depth,
            ViewImages::Render(r) => &r.depth,
        }
    }

    fn semantic_image(&self) -> Option<&SemanticImage> {
        match &self.images {
            ViewImages::Observation(obs, i) => obs.privileged.as_ref().map(|p| &p.semantic[*i]),
            ViewImages::Render(r) => Some(&r.semantic),
        }
    }
}

/// A read-only NumPy array of `shape` holding a copy of `data`.
fn frozen_array<T: numpy::Element + Copy>(
    py: Python<'_>,
    data: &[T],
    shape: &[usize],
) -> PyResult<Py<PyAny>> {
    let array = PyArray1::from_slice(py, data).reshape(shape)?;
    let kwargs = PyDict::new(py);
    kwargs.set_item("write", false)?;
    array.call_method("setflags", (), Some(&kwargs))?;
    Ok(array.into_any().unbind())
}

#[pymethods]
impl PyView {
    /// The view's angle α in degrees, clockwise from the heading: 30, 90, 150, 210, 270 or 330.
    #[getter]
    fn label_deg(&self) -> u16 {
        self.label.degrees()
    }

    /// sRGB colour, `uint8` of shape (H, W, 3), shaded on first access.
    #[getter]
    fn rgb(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        self.rgb
            .get_or_try_init(py, || {
                let lazy = self.rgb_image().clone();
                let (w, h) = (lazy.width() as usize, lazy.height() as usize);
                py.detach(|| {
                    lazy.get();
                });
                let image = lazy.get();
                frozen_array(py, image.as_slice().as_flattened(), &[h, w, 3])
            })
            .map(|a| a.clone_ref(py))
    }

    /// z-depth along the optical axis in metres, `float32` of shape (H, W); 0 where nothing is
    /// hit within range.
    #[getter]
    fn depth(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        self.depth
            .get_or_try_init(py, || {
                let d = self.depth_image();
                frozen_array(py, d.as_slice(), &[d.height() as usize, d.width() as usize])
            })
            .map(|a| a.clone_ref(py))
    }

    /// Instance ids (as in `Scene.objects`), `uint32` of shape (H, W), 0 where there is no
    /// object; None without the privileged channel.
    #[getter]
    fn semantic(&self, py: Python<'_>) -> PyResult<Option<Py<PyAny>>> {
        let Some(s) = self.semantic_image() else { return Ok(None) };
        self.semantic
            .get_or_try_init(py, || {
                frozen_array(py, s.as_slice(), &[s.height() as usize, s.width() as usize])
            })
            .map(|a| Some(a.clone_ref(py)))
    }

    fn __repr__(&self) -> String {
        let d = self.depth_image();
        format!(
            "View(label_deg={}, width={}, height={})",
            self.label.degrees(),
            d.width(),
            d.height()
        )
    }
}

/// The six views around the agent (α = 30, 90, 150, 210, 270, 330, clockwise from the heading)
/// and its pose: what the agent decides on. From `Simulator.reset/step`, or built from your own
/// arrays (`Observation(pose, rgb=[...], depth=[...])`, six of each, in α order).
#[pyclass(module = "rememnav._native", name = "Observation", frozen)]
pub(crate) struct PyObservation {
    pub(crate) obs: Arc<Observation>,
    done: bool,
    views: PyOnceLock<Py<PyTuple>>,
}

impl PyObservation {
    /// Wraps a Rust observation; `done` says whether the episode ended with it.
    pub(crate) fn wrap(obs: Observation, done: bool) -> Self {
        Self { obs: Arc::new(obs), done, views: PyOnceLock::new() }
    }
}

/// The `index`-th array of `arrays` (named `what`) as a contiguous `T` array of `rank`
/// dimensions, copied out in row-major order; its shape.
fn array_data<T: numpy::Element + Copy>(
    arrays: &[Bound<'_, PyAny>],
    index: usize,
    what: &str,
    dtype: &str,
    rank: usize,
) -> PyResult<(Vec<T>, Vec<usize>)> {
    let item = &arrays[index];
    let describe = || {
        let dtype = item.getattr("dtype").map_or_else(|_| "?".to_owned(), |d| d.to_string());
        let shape = item.getattr("shape").map_or_else(|_| "?".to_owned(), |s| s.to_string());
        format!(
            "{} with dtype {dtype} and shape {shape}",
            item.get_type().name().map_or_else(|_| "?".to_owned(), |n| n.to_string())
        )
    };
    let array: PyReadonlyArrayDyn<'_, T> = item.extract().map_err(|_| {
        PyTypeError::new_err(format!(
            "{what}[{index}] must be a numpy.ndarray of dtype {dtype}, got {}",
            describe()
        ))
    })?;
    if array.ndim() != rank {
        return Err(PyValueError::new_err(format!(
            "{what}[{index}] must have {rank} dimensions, got shape {:?}",
            array.shape()
        )));
    }
    let shape = array.shape().to_vec();
    let data = match array.as_slice() {
        Ok(slice) => slice.to_vec(),
        Err(_) => array.as_array().iter().copied().collect(),
    };
    Ok((data, shape))
}

/// Six arrays from a Python sequence named `what`.
fn six<'py>(value: &Bound<'py, PyAny>, what: &str) -> PyResult<Vec<Bound<'py, PyAny>>> {
    let items: Vec<Bound<'py, PyAny>> = value
        .try_iter()
        .map_err(|_| {
            PyTypeError::new_err(format!(
                "{what} must be a sequence of 6 arrays (views 30, 90, 150, 210, 270, 330)"
            ))
        })?
        .collect::<PyResult<_>>()?;
    if items.len() != 6 {
        return Err(PyValueError::new_err(format!(
            "{what} must hold 6 arrays (views 30, 90, 150, 210, 270, 330), got {}",
            items.len()
        )));
    }
    Ok(items)
}

#[pymethods]
impl PyObservation {
    /// An observation from your own images (the habitat-lab case): `rgb` six `uint8` (H, W, 3)
    /// arrays and `depth` six `float32` (H, W) z-depth arrays in metres (0 = no reading), in
    /// view order α = 30, 90, 150, 210, 270, 330 (clockwise from the heading; view α's camera
    /// looks along yaw ψ − α). `semantic` (six `uint32` (H, W) instance-id arrays) and
    /// `instance_categories` (category name per instance id, "" for none) form the privileged
    /// channel that only the oracle backends read. The camera is pinhole with `hfov_deg`, mounted
    /// `camera_height_m` above the floor and pitched by `camera_tilt_rad` (negative looks down).
    /// The arrays are copied.
    #[new]
    #[pyo3(signature = (pose, rgb, depth, *, semantic = None, instance_categories = None, step = 0, hfov_deg = None, camera_height_m = None, camera_tilt_rad = None))]
    #[allow(clippy::too_many_arguments, reason = "keyword arguments of the Python constructor")]
    fn new(
        pose: PyPose,
        rgb: &Bound<'_, PyAny>,
        depth: &Bound<'_, PyAny>,
        semantic: Option<&Bound<'_, PyAny>>,
        instance_categories: Option<Vec<String>>,
        step: u32,
        hfov_deg: Option<f64>,
        camera_height_m: Option<f64>,
        camera_tilt_rad: Option<f64>,
    ) -> PyResult<Self> {
        let rgb = six(rgb, "rgb")?;
        let depth = six(depth, "depth")?;
        let (_, first_shape) = array_data::<f32>(&depth, 0, "depth", "float32", 2)?;
        let (h, w) = (first_shape[0], first_shape[1]);
        let to_u32 = |n: usize, what: &str| {
            u32::try_from(n).map_err(|_| PyValueError::new_err(format!("{what} {n} is too large")))
        };
        let (width, height) = (to_u32(w, "image width")?, to_u32(h, "image height")?);
        let hfov_rad = hfov_deg.unwrap_or(rememnav_geometry::DEFAULT_HFOV_DEG).to_radians();
        let intrinsics =
            CameraIntrinsics::new(width, height, hfov_rad).map_err(|e| geometry_error(&e))?;
        let mount = CameraMount::new(
            camera_height_m.unwrap_or(rememnav_geometry::DEFAULT_CAMERA_HEIGHT_M),
            camera_tilt_rad.unwrap_or(rememnav_geometry::DEFAULT_CAMERA_TILT_RAD),
        )
        .map_err(|e| geometry_error(&e))?;
        let check = |what: &str, i: usize, shape: &[usize], expected: &[usize]| {
            if shape == expected {
                Ok(())
            } else {
                Err(PyValueError::new_err(format!(
                    "{what}[{i}] must have shape {expected:?} (the size of depth[0]), got {shape:?}"
                )))
            }
        };
        let mut views = Vec::with_capacity(6);
        for (i, label) in ViewLabel::ALL.into_iter().enumerate() {
            let (d, d_shape) = array_data::<f32>(&depth, i, "depth", "float32", 2)?;
            check("depth", i, &d_shape, &[h, w])?;
            let (c, c_shape) = array_data::<u8>(&rgb, i, "rgb", "uint8", 3)?;
            check("rgb", i, &c_shape, &[h, w, 3])?;
            let pixels: Vec<[u8; 3]> = c.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect();
            let rgb_image =
                ImageBuf::from_vec(width, height, pixels).map_err(|e| geometry_error(&e))?;
            let depth_image =
                ImageBuf::from_vec(width, height, d).map_err(|e| geometry_error(&e))?;
            views.push(ViewObservation {
                view: label,
                rgb: LazyRgbImage::ready(rgb_image),
                depth: depth_image,
            });
        }
        let privileged = match semantic {
            None => {
                if instance_categories.is_some() {
                    return Err(PyValueError::new_err("instance_categories needs semantic"));
                }
                None
            }
            Some(semantic) => {
                let semantic = six(semantic, "semantic")?;
                let mut images = Vec::with_capacity(6);
                for i in 0..6 {
                    let (s, s_shape) = array_data::<u32>(&semantic, i, "semantic", "uint32", 2)?;
                    check("semantic", i, &s_shape, &[h, w])?;
                    images.push(
                        ImageBuf::from_vec(width, height, s).map_err(|e| geometry_error(&e))?,
                    );
                }
                let semantic: [SemanticImage; 6] = images
                    .try_into()
                    .map_err(|_| PyValueError::new_err("semantic must hold 6 arrays"))?;
                Some(PrivilegedObservation {
                    semantic,
                    instance_categories: Arc::new(instance_categories.unwrap_or_default()),
                })
            }
        };
        let views: [ViewObservation; 6] = views
            .try_into()
            .map_err(|_| PyValueError::new_err("rgb and depth must hold 6 arrays"))?;
        Ok(Self::wrap(
            Observation {
                step,
                pose: pose.pose,
                // The caller's localisation: whether it is the truth is theirs to know.
                pose_source: rememnav_geometry::PoseSource::External,
                intrinsics,
                mount,
                views,
                privileged,
            },
            false,
        ))
    }

    /// Decision step t of this observation (0 after reset).
    #[getter]
    fn step(&self) -> u32 {
        self.obs.step
    }

    /// The agent's pose.
    #[getter]
    fn pose(&self) -> PyPose {
        PyPose { pose: self.obs.pose }
    }

    /// Where `pose` comes from: `"ground_truth"` (the simulator without odometry drift),
    /// `"odometry"` (the simulator's drifting odometry; the truth is `Simulator.true_pose`) or
    /// `"external"` (an observation built from your own images and pose).
    #[getter]
    fn pose_source(&self) -> &'static str {
        self.obs.pose_source.as_str()
    }

    /// Whether the episode ended with this observation (STOP or the step limit).
    #[getter]
    fn done(&self) -> bool {
        self.done
    }

    /// The six views, in α order (30, 90, 150, 210, 270, 330).
    #[getter]
    fn views(&self, py: Python<'_>) -> PyResult<Py<PyTuple>> {
        self.views
            .get_or_try_init(py, || {
                let views = (0..6)
                    .map(|i| {
                        let label = self.obs.views[i].view;
                        Py::new(
                            py,
                            PyView::new(label, ViewImages::Observation(Arc::clone(&self.obs), i)),
                        )
                    })
                    .collect::<PyResult<Vec<_>>>()?;
                Ok(PyTuple::new(py, views)?.unbind())
            })
            .map(|t| t.clone_ref(py))
    }

    /// The view with angle `label_deg` (30, 90, 150, 210, 270 or 330).
    fn view(&self, py: Python<'_>, label_deg: i64) -> PyResult<Py<PyAny>> {
        let label = ViewLabel::from_degrees(label_deg).map_err(|e| geometry_error(&e))?;
        Ok(self.views(py)?.bind(py).get_item(label.index())?.unbind())
    }

    /// Image width and height in pixels, `(W, H)`.
    #[getter]
    fn size_px(&self) -> (u32, u32) {
        (self.obs.intrinsics.width(), self.obs.intrinsics.height())
    }

    /// Horizontal field of view in radians.
    #[getter]
    fn hfov_rad(&self) -> f64 {
        self.obs.intrinsics.hfov_rad()
    }

    /// Category name per instance id ("" for ids without one); None without the privileged
    /// channel.
    #[getter]
    fn instance_categories(&self) -> Option<Vec<String>> {
        self.obs.privileged.as_ref().map(|p| p.instance_categories.to_vec())
    }

    fn __repr__(&self) -> String {
        let p = &self.obs.pose;
        format!(
            "Observation(step={}, pose=Pose(x={:.3}, y={:.3}, yaw_rad={:.3}), size_px=({}, {}), privileged={}, done={})",
            self.obs.step,
            p.position.x,
            p.position.y,
            p.yaw_rad,
            self.obs.intrinsics.width(),
            self.obs.intrinsics.height(),
            if self.obs.privileged.is_some() { "True" } else { "False" },
            if self.done { "True" } else { "False" }
        )
    }
}
