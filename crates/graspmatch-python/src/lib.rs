//! # graspmatch-python
//!
//! The `graspmatch` Python package's native module (`graspmatch._native`), on the library
//! pipelines of `graspmatch-pipeline`: the same settings, the same scores as the CLI.
//! Arrays in and out are numpy arrays; poses are `(M, 7)` rows `[x, y, z, qx, qy, qz, qw]`
//! or `(M, 4, 4)` matrices of `world_from_gripper` in the INTERFACE.md gripper frame (x
//! the approach, y the closing axis). Work runs without the GIL. Bad input raises
//! `ValueError` (a missing or unreadable file `OSError`) with the CLI's one-line message.
//!
//! Built with maturin (`pip install crates/graspmatch-python`); see README "Python".

use std::path::PathBuf;
use std::sync::Arc;

use graspmatch_core::{GridSpec, MatchMode, Status};
use graspmatch_db::{Database, LabelSet};
use graspmatch_pipeline::{Evaluator, EvaluatorOptions, PipelineError, ScoreKind};
use graspmatch_sensor::{Observations, View};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

mod convert;

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn pipeline_error(e: PipelineError) -> PyErr {
    match e {
        PipelineError::Db(graspmatch_db::DbError::Io { .. })
        | PipelineError::Sensor(graspmatch_sensor::SensorError::Io { .. })
        | PipelineError::Geometry(graspmatch_geometry::GeometryError::Io { .. })
        | PipelineError::Io { .. } => PyOSError::new_err(e.to_string()),
        e => value_error(e),
    }
}

/// `obj` as a float64 numpy array (any array-like; numpy converts it), with its shape and
/// its values in row-major order.
fn floats(py: Python<'_>, obj: &Bound<'_, PyAny>, what: &str) -> PyResult<(Vec<usize>, Vec<f64>)> {
    let np = py.import("numpy")?;
    let arr = np
        .call_method1("ascontiguousarray", (obj, "float64"))
        .map_err(|e| value_error(format!("{what}: not an array of numbers ({e})")))?;
    let arr: PyReadonlyArrayDyn<'_, f64> = arr
        .extract()
        .map_err(|e| value_error(format!("{what}: {e}")))?;
    let shape = arr.shape().to_vec();
    let data = arr.as_array().iter().copied().collect();
    Ok((shape, data))
}

/// The observations the keyword arguments describe: a cloud (`points` + `viewpoint`) or a
/// depth image (`depth` + `intrinsics` + `camera_pose`), or both.
fn observations(
    py: Python<'_>,
    points: Option<&Bound<'_, PyAny>>,
    viewpoint: Option<&Bound<'_, PyAny>>,
    depth: Option<&Bound<'_, PyAny>>,
    intrinsics: Option<&Bound<'_, PyAny>>,
    camera_pose: Option<&Bound<'_, PyAny>>,
) -> PyResult<Observations> {
    let mut views: Vec<View> = Vec::new();
    match (points, viewpoint) {
        (Some(p), Some(v)) => {
            let (_, vd) = floats(py, v, "viewpoint")?;
            let origin = convert::vec3(&vd, "viewpoint").map_err(value_error)?;
            let (shape, data) = floats(py, p, "points")?;
            let (view, _) = convert::cloud(&shape, &data, origin).map_err(value_error)?;
            views.push(view);
        }
        (Some(_), None) => {
            return Err(value_error(
                "points need the sensor's viewpoint (x, y, z) to trace its rays",
            ));
        }
        (None, Some(_)) => return Err(value_error("viewpoint given without points")),
        (None, None) => {}
    }
    match (depth, intrinsics, camera_pose) {
        (Some(d), Some(k), Some(c)) => {
            let (kshape, kd) = floats(py, k, "intrinsics")?;
            let k4 = match (kshape.as_slice(), kd.as_slice()) {
                ([4], [fx, fy, cx, cy]) => [*fx, *fy, *cx, *cy],
                ([3, 3], [fx, _, cx, _, fy, cy, ..]) => [*fx, *fy, *cx, *cy],
                _ => {
                    return Err(value_error(format!(
                        "intrinsics must be [fx, fy, cx, cy] or a 3 x 3 matrix K, got shape {kshape:?}"
                    )));
                }
            };
            let (cshape, cd) = floats(py, c, "camera_pose")?;
            let world_from_camera =
                convert::pose(&cshape, &cd, "camera_pose").map_err(value_error)?;
            let (shape, data) = floats(py, d, "depth")?;
            views.push(convert::depth(&shape, &data, k4, world_from_camera).map_err(value_error)?);
        }
        (None, None, None) => {}
        _ => {
            return Err(value_error(
                "a depth image needs depth, intrinsics and camera_pose together",
            ));
        }
    }
    if views.is_empty() {
        return Err(value_error(
            "no sensor input: give points and viewpoint, or depth, intrinsics and camera_pose",
        ));
    }
    py.detach(|| Observations::new(views)).map_err(value_error)
}

fn status_name(s: Status) -> &'static str {
    match s {
        Status::Matched => "matched",
        Status::AllUnknown => "all_unknown",
        Status::NoMatch => "no_match",
        Status::Collides => "collides",
    }
}

/// A graspmatch database file, checked on opening and read into memory (a snapshot: the file
/// changing afterwards changes nothing), or memory-mapped when asked.
#[pyclass(name = "Database", module = "graspmatch", frozen)]
struct PyDatabase {
    inner: Arc<Database>,
}

#[pymethods]
impl PyDatabase {
    /// Opens and checks the database file at `path`, read into memory; with `mmap=True`,
    /// memory-mapped instead (no copy, pages shared between processes, but another program
    /// truncating the file while it is open kills the process with SIGBUS).
    #[new]
    #[pyo3(signature = (path, mmap = false))]
    fn new(py: Python<'_>, path: PathBuf, mmap: bool) -> PyResult<Self> {
        let storage = if mmap {
            graspmatch_db::Storage::Map
        } else {
            graspmatch_db::Storage::Read
        };
        let db = py
            .detach(|| Database::open_with(&path, storage))
            .map_err(|e| pipeline_error(e.into()))?;
        Ok(Self {
            inner: Arc::new(db),
        })
    }

    /// Opens and checks the database file at `path` (the same as `Database(path, mmap)`).
    #[staticmethod]
    #[pyo3(signature = (path, mmap = false))]
    fn open(py: Python<'_>, path: PathBuf, mmap: bool) -> PyResult<Self> {
        Self::new(py, path, mmap)
    }

    /// True when the file is memory-mapped rather than read into memory.
    #[getter]
    fn mapped(&self) -> bool {
        self.inner.is_mapped()
    }

    /// Number of grids (grasps) in the database.
    fn __len__(&self) -> usize {
        self.inner.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "graspmatch.Database('{}', {} grids, gripper '{}')",
            self.inner.path().display(),
            self.inner.len(),
            self.inner.metadata().gripper.name
        )
    }

    /// The file's path.
    #[getter]
    fn path(&self) -> PathBuf {
        self.inner.path().to_path_buf()
    }

    /// What the database holds: a dict with `path`, `format_version`, `entries`,
    /// `side_m`, `levels`, `gripper` (a dict of its dimensions, metres), `label_kind`,
    /// `objects` (names), `matching` (the parameters evaluation uses, as JSON text) and
    /// `calibrated`.
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let db = &self.inner;
        let m = db.metadata();
        let d = PyDict::new(py);
        d.set_item("path", db.path().display().to_string())?;
        d.set_item("format_version", db.format_version())?;
        d.set_item("entries", db.len())?;
        d.set_item("side_m", m.spec.side_m())?;
        d.set_item("levels", m.spec.levels().to_vec())?;
        let g = PyDict::new(py);
        g.set_item("name", &m.gripper.name)?;
        g.set_item("max_opening_m", m.gripper.max_opening_m)?;
        g.set_item("finger_length_m", m.gripper.finger_length_m)?;
        g.set_item("pad_height_m", m.gripper.pad_height_m)?;
        g.set_item("finger_thickness_m", m.gripper.finger_thickness_m)?;
        g.set_item("palm_depth_m", m.gripper.palm_depth_m)?;
        g.set_item("palm_width_m", m.gripper.palm_width_m)?;
        g.set_item("palm_height_m", m.gripper.palm_height_m)?;
        d.set_item("gripper", g)?;
        d.set_item("label_kind", &m.label_kind)?;
        d.set_item(
            "objects",
            PyList::new(py, m.sources.iter().map(|s| s.name.as_str()))?,
        )?;
        let config =
            graspmatch_pipeline::settings::config_for_db(db, None).map_err(pipeline_error)?;
        d.set_item(
            "matching",
            serde_json::to_string(&config).map_err(value_error)?,
        )?;
        d.set_item(
            "calibrated",
            graspmatch_pipeline::settings::calibration_for_db(db)
                .map_err(pipeline_error)?
                .is_some(),
        )?;
        Ok(d)
    }
}

/// Scores grasps against a database with settled settings.
#[pyclass(name = "Evaluator", module = "graspmatch", frozen)]
struct PyEvaluator {
    inner: Evaluator,
}

#[pymethods]
impl PyEvaluator {
    /// An evaluator of `db` (a `Database` or a path). `preset` names matching parameters
    /// (default: those the database records, else `relaxed-symmetric`); `score` is
    /// `"matching"`, `"hybrid"` or `"probability"` (default: the database's choice, the
    /// probability on a calibrated database); `labels` is `"stored"`, `"metric"` or
    /// `"physics"`; `mode` is `"pruned"` or `"exhaustive"`.
    #[new]
    #[pyo3(signature = (db, preset=None, score=None, labels="stored", mode="pruned"))]
    fn new(
        py: Python<'_>,
        db: &Bound<'_, PyAny>,
        preset: Option<&str>,
        score: Option<&str>,
        labels: &str,
        mode: &str,
    ) -> PyResult<Self> {
        let db = match db.cast::<PyDatabase>() {
            Ok(d) => d.get().inner.clone(),
            Err(_) => {
                let path: PathBuf = db.extract().map_err(|_| {
                    value_error("db must be a graspmatch.Database or a path to a database file")
                })?;
                PyDatabase::new(py, path, false)?.inner
            }
        };
        let config = preset
            .map(graspmatch_pipeline::settings::preset)
            .transpose()
            .map_err(pipeline_error)?;
        let score = score
            .map(ScoreKind::parse)
            .transpose()
            .map_err(pipeline_error)?;
        let labels = match labels {
            "stored" => LabelSet::Stored,
            "metric" => LabelSet::Metric,
            "physics" => LabelSet::Physics,
            other => {
                return Err(value_error(format!(
                    "unknown labels '{other}' (known: stored, metric, physics)"
                )));
            }
        };
        let mode = match mode {
            "pruned" => MatchMode::Pruned,
            "exhaustive" => MatchMode::Exhaustive,
            other => {
                return Err(value_error(format!(
                    "unknown mode '{other}' (known: pruned, exhaustive)"
                )));
            }
        };
        let inner = Evaluator::new(
            db,
            EvaluatorOptions {
                config,
                score,
                labels,
                gripper: None,
                mode,
            },
        )
        .map_err(pipeline_error)?;
        Ok(Self { inner })
    }

    /// The matching parameters in use, as JSON text.
    #[getter]
    fn config(&self) -> PyResult<String> {
        serde_json::to_string(self.inner.config()).map_err(value_error)
    }

    /// The score reported: `"matching"`, `"hybrid"` or `"probability"`.
    #[getter]
    fn score_kind(&self) -> &'static str {
        match self.inner.rule().kind() {
            ScoreKind::Matching => "matching",
            ScoreKind::Hybrid => "hybrid",
            ScoreKind::Probability => "probability",
        }
    }

    /// Scores `grasps` (`(M, 7)` or `(M, 4, 4)`, `world_from_gripper` in the frame of the
    /// sensor data) from a point cloud (`points` `(N, 3)` metres and the sensor's
    /// `viewpoint`) or a depth image (`depth` `(H, W)` metres, `intrinsics` `[fx, fy, cx, cy]`
    /// or `K`, `camera_pose` of the optical frame), or both. Returns a dict of arrays of
    /// length M: `score`, `matching`, `baseline`, `known_fraction`, `nearby_matching`
    /// (float64; NaN unless the database's calibration reads the score at the grasp's
    /// nearby poses), `status` (a list of `matched`, `all_unknown`, `no_match`, `collides`)
    /// and `neighbours` (int64).
    #[pyo3(signature = (grasps, *, points=None, viewpoint=None, depth=None, intrinsics=None, camera_pose=None))]
    #[allow(clippy::too_many_arguments)]
    fn evaluate<'py>(
        &self,
        py: Python<'py>,
        grasps: &Bound<'py, PyAny>,
        points: Option<&Bound<'py, PyAny>>,
        viewpoint: Option<&Bound<'py, PyAny>>,
        depth: Option<&Bound<'py, PyAny>>,
        intrinsics: Option<&Bound<'py, PyAny>>,
        camera_pose: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (shape, data) = floats(py, grasps, "grasps")?;
        let poses = convert::poses(&shape, &data, "grasps").map_err(value_error)?;
        let obs = observations(py, points, viewpoint, depth, intrinsics, camera_pose)?;
        let results = py
            .detach(|| self.inner.evaluate(&obs, &poses))
            .map_err(pipeline_error)?;
        let d = PyDict::new(py);
        let col = |f: fn(&graspmatch_pipeline::GraspResult) -> f64| {
            PyArray1::from_vec(py, results.iter().map(f).collect())
        };
        d.set_item("score", col(|r| r.score))?;
        d.set_item("matching", col(|r| r.matching))?;
        d.set_item("baseline", col(|r| r.baseline))?;
        d.set_item("known_fraction", col(|r| r.known_fraction))?;
        d.set_item(
            "nearby_matching",
            col(|r| r.nearby_matching.unwrap_or(f64::NAN)),
        )?;
        d.set_item(
            "status",
            PyList::new(py, results.iter().map(|r| status_name(r.status)))?,
        )?;
        d.set_item(
            "neighbours",
            PyArray1::from_vec(
                py,
                results.iter().map(|r| r.neighbours.len() as i64).collect(),
            ),
        )?;
        Ok(d)
    }

    /// Plans grasps on the objects seen (the same sensor arguments as `evaluate`), as
    /// `graspmatch plan` does (ranked as it ranks, which on a physics-labelled database is
    /// by the matching score even when `score_kind` is the probability): at most `top` grasps, best first, from `candidates` sampled;
    /// `region` `[xmin, ymin, zmin, xmax, ymax, zmax]` and `cluster` (0 = the largest
    /// object) restrict it; `min_score` drops weaker grasps (default: 0.2 for a calibrated
    /// probability, else 0). Returns a dict: `grasps` `(K, 7)`, `score`, `matching`,
    /// `baseline`, `known_fraction` (float64), `status` (list), `cluster` (int64), and
    /// `refusals` (why objects got no grasp; all of them when K is 0).
    #[pyo3(signature = (*, points=None, viewpoint=None, depth=None, intrinsics=None, camera_pose=None, top=10, candidates=500, region=None, cluster=None, seed=1, min_score=None))]
    #[allow(clippy::too_many_arguments)]
    fn plan<'py>(
        &self,
        py: Python<'py>,
        points: Option<&Bound<'py, PyAny>>,
        viewpoint: Option<&Bound<'py, PyAny>>,
        depth: Option<&Bound<'py, PyAny>>,
        intrinsics: Option<&Bound<'py, PyAny>>,
        camera_pose: Option<&Bound<'py, PyAny>>,
        top: usize,
        candidates: usize,
        region: Option<&Bound<'py, PyAny>>,
        cluster: Option<usize>,
        seed: u64,
        min_score: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        use graspmatch_pipeline::PlanOrPipeline;
        use graspmatch_plan::PlanError;
        if top == 0 || candidates == 0 {
            return Err(value_error("top and candidates must be at least 1"));
        }
        let region = match region {
            None => None,
            Some(r) => {
                let (_, r) = floats(py, r, "region")?;
                match r.as_slice() {
                    [x0, y0, z0, x1, y1, z1]
                        if r.iter().all(|v| v.is_finite()) && x0 <= x1 && y0 <= y1 && z0 <= z1 =>
                    {
                        Some([
                            [*x0 as f32, *y0 as f32, *z0 as f32],
                            [*x1 as f32, *y1 as f32, *z1 as f32],
                        ])
                    }
                    _ => {
                        return Err(value_error(
                            "region needs [xmin, ymin, zmin, xmax, ymax, zmax] with min <= max",
                        ));
                    }
                }
            }
        };
        let db = self.inner.database();
        let kind = graspmatch_pipeline::settings::plan_score_for_db(self.inner.asked_score(), db)
            .map_err(pipeline_error)?;
        let base =
            graspmatch_pipeline::plan_params(db, kind, candidates, top).map_err(pipeline_error)?;
        let min_score = min_score.unwrap_or(base.min_score);
        if !(0.0..=1.0).contains(&min_score) {
            return Err(value_error(format!(
                "min_score must be in [0, 1], got {min_score}"
            )));
        }
        let params = graspmatch_plan::PlanParams {
            region,
            cluster,
            seed,
            min_score,
            ..base
        };
        let obs = observations(py, points, viewpoint, depth, intrinsics, camera_pose)?;
        let (grasps, refusals) = match py.detach(|| self.inner.plan(&obs, &params)) {
            Ok(p) => (p.grasps, p.refusals.iter().map(|r| r.to_string()).collect()),
            Err(PlanOrPipeline::Plan(PlanError::NoGrasp(r))) => {
                (Vec::new(), r.iter().map(|r| r.to_string()).collect())
            }
            Err(PlanOrPipeline::Plan(PlanError::Nothing(why))) => (Vec::new(), vec![why]),
            Err(e) => return Err(value_error(e)),
        };
        let refusals: Vec<String> = refusals;
        let k = grasps.len();
        let d = PyDict::new(py);
        let rows: Vec<f64> = grasps
            .iter()
            .flat_map(|g| convert::pose_to_row(&g.pose))
            .collect();
        d.set_item("grasps", PyArray1::from_vec(py, rows).reshape([k, 7])?)?;
        let col = |f: fn(&graspmatch_plan::PlannedGrasp) -> f64| {
            PyArray1::from_vec(py, grasps.iter().map(f).collect())
        };
        d.set_item("score", col(|g| g.score))?;
        d.set_item("matching", col(|g| g.evaluation.score))?;
        d.set_item("baseline", col(|g| g.baseline))?;
        d.set_item("known_fraction", col(|g| g.evaluation.known_fraction))?;
        d.set_item(
            "status",
            PyList::new(py, grasps.iter().map(|g| status_name(g.evaluation.status)))?,
        )?;
        d.set_item(
            "cluster",
            PyArray1::from_vec(py, grasps.iter().map(|g| g.cluster as i64).collect()),
        )?;
        d.set_item("refusals", refusals)?;
        Ok(d)
    }
}

/// The finest grid around one grasp (`(7,)` or `(4, 4)` `world_from_gripper`), traced
/// from the sensor data as `Evaluator.evaluate` takes it: an `(n, n, n)` int8 array indexed
/// `[i, j, k]` along the gripper's x (approach), y (closing) and z axes, 1 occupied, 0
/// empty, -1 unknown. `cells` (n) and `side_m` set the grid (the database default: 40
/// cells on a 0.12 m cube).
#[pyfunction]
#[pyo3(signature = (grasp, *, points=None, viewpoint=None, depth=None, intrinsics=None, camera_pose=None, cells=40, side_m=0.12))]
#[allow(clippy::too_many_arguments)]
fn extract_grid<'py>(
    py: Python<'py>,
    grasp: &Bound<'py, PyAny>,
    points: Option<&Bound<'py, PyAny>>,
    viewpoint: Option<&Bound<'py, PyAny>>,
    depth: Option<&Bound<'py, PyAny>>,
    intrinsics: Option<&Bound<'py, PyAny>>,
    camera_pose: Option<&Bound<'py, PyAny>>,
    cells: usize,
    side_m: f32,
) -> PyResult<Bound<'py, PyAny>> {
    let (shape, data) = floats(py, grasp, "grasp")?;
    let pose = convert::pose(&shape, &data, "grasp").map_err(value_error)?;
    let spec = GridSpec::new(side_m, vec![cells]).map_err(value_error)?;
    let obs = observations(py, points, viewpoint, depth, intrinsics, camera_pose)?;
    let grid = py.detach(|| obs.extract(&pose, &spec));
    let n = grid.n();
    let mut out = vec![0i8; n * n * n];
    // Row-major [i, j, k]: k fastest.
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                out[(i * n + j) * n + k] = match grid.get(i, j, k) {
                    graspmatch_core::Cell::Occupied => 1,
                    graspmatch_core::Cell::Empty => 0,
                    graspmatch_core::Cell::Unknown => -1,
                };
            }
        }
    }
    Ok(PyArray1::from_vec(py, out).reshape([n, n, n])?.into_any())
}

/// Reads a point cloud file (PCD or PLY, metres): `(points, viewpoint)`, points an
/// `(N, 3)` float64 array without non-finite rows, viewpoint the file's sensor origin
/// `(3,)` or `None`.
#[pyfunction]
fn read_cloud<'py>(
    py: Python<'py>,
    path: PathBuf,
) -> PyResult<(Bound<'py, PyAny>, Option<Vec<f64>>)> {
    let c = py
        .detach(|| graspmatch_sensor::io::read_cloud(&path))
        .map_err(|e| pipeline_error(e.into()))?;
    let n = c.points.len();
    let flat: Vec<f64> = c
        .points
        .iter()
        .flat_map(|p| [f64::from(p.x), f64::from(p.y), f64::from(p.z)])
        .collect();
    let points = PyArray1::from_vec(py, flat).reshape([n, 3])?.into_any();
    let viewpoint = c.viewpoint.map(|v| {
        let t = v.translation;
        vec![f64::from(t.x), f64::from(t.y), f64::from(t.z)]
    });
    Ok((points, viewpoint))
}

/// Renders the depth image a VGA depth camera (640 × 480, 58° horizontal field of view)
/// at `eye` looking at `target` would return of `meshes` (a list of `(vertices (V, 3),
/// faces (F, 3))` pairs, world frame, metres) standing on the table `z = table_z` (`None`:
/// no table), with `noise` (`"none"`, `"kinect"`, `"stereo"`) reproducible from `seed`.
/// Returns a dict with `depth` `(480, 640)` float32 metres (0: no return), `intrinsics`
/// `[fx, fy, cx, cy]` and `camera_pose` `(4, 4)`, ready for `Evaluator.evaluate(depth=...)`.
#[pyfunction]
#[pyo3(signature = (meshes, *, eye, target, table_z=Some(0.0), noise="kinect", seed=1))]
fn simulate_depth<'py>(
    py: Python<'py>,
    meshes: Vec<(Bound<'py, PyAny>, Bound<'py, PyAny>)>,
    eye: &Bound<'py, PyAny>,
    target: &Bound<'py, PyAny>,
    table_z: Option<f64>,
    noise: &str,
    seed: u64,
) -> PyResult<Bound<'py, PyDict>> {
    use graspmatch_sensor::simulate::{NoiseModel, SimScene};
    let noise = match noise {
        "none" => NoiseModel::none(),
        "kinect" => NoiseModel::kinect(),
        "stereo" => NoiseModel::stereo(),
        other => {
            return Err(value_error(format!(
                "unknown noise model '{other}' (none, kinect, stereo)"
            )));
        }
    };
    let mut objects = Vec::with_capacity(meshes.len());
    for (i, (v, f)) in meshes.iter().enumerate() {
        let (vshape, vd) = floats(py, v, "vertices")?;
        let (fshape, fd) = floats(py, f, "faces")?;
        if !matches!(vshape.as_slice(), [_, 3]) || !matches!(fshape.as_slice(), [_, 3]) {
            return Err(value_error(format!(
                "mesh {i}: vertices and faces must be (V, 3) and (F, 3) arrays, got {vshape:?} and {fshape:?}"
            )));
        }
        if vd.iter().any(|x| !x.is_finite()) {
            return Err(value_error(format!("mesh {i}: non-finite vertex")));
        }
        let nv = vshape[0];
        let mut triangles = Vec::with_capacity(fshape[0]);
        for t in fd.chunks_exact(3) {
            let mut tri = [0u32; 3];
            for (o, &x) in tri.iter_mut().zip(t) {
                if !(x >= 0.0 && x < nv as f64 && x.fract() == 0.0) {
                    return Err(value_error(format!(
                        "mesh {i}: face index {x} is not a vertex (0 to {})",
                        nv.saturating_sub(1)
                    )));
                }
                *o = x as u32;
            }
            triangles.push(tri);
        }
        let vertices = vd
            .chunks_exact(3)
            .map(|p| glam::Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32))
            .collect();
        objects.push(
            graspmatch_geometry::Mesh::new(vertices, triangles)
                .map_err(|e| value_error(format!("mesh {i}: {e}")))?,
        );
    }
    let (_, ed) = floats(py, eye, "eye")?;
    let (_, td) = floats(py, target, "target")?;
    let eye = convert::vec3(&ed, "eye").map_err(value_error)?;
    let target = convert::vec3(&td, "target").map_err(value_error)?;
    if (target - eye).length() < 1e-6 {
        return Err(value_error("eye and target must differ"));
    }
    if table_z.is_some_and(|z| !z.is_finite()) {
        return Err(value_error("table_z must be finite or None"));
    }
    let camera = graspmatch_sensor::look_at(eye, target);
    let intrinsics = graspmatch_sensor::Intrinsics::vga();
    let image = py.detach(|| {
        SimScene::new(&objects, table_z.map(|z| z as f32))
            .map(|s| s.render(&intrinsics, &camera, &noise, seed))
    });
    let image = image.map_err(|e| value_error(e.to_string()))?;
    let d = PyDict::new(py);
    let (w, h) = (intrinsics.width as usize, intrinsics.height as usize);
    d.set_item(
        "depth",
        PyArray1::from_vec(py, image.depth_m).reshape([h, w])?,
    )?;
    d.set_item(
        "intrinsics",
        vec![
            f64::from(intrinsics.fx),
            f64::from(intrinsics.fy),
            f64::from(intrinsics.cx),
            f64::from(intrinsics.cy),
        ],
    )?;
    d.set_item(
        "camera_pose",
        PyArray1::from_vec(py, convert::pose_to_matrix(&camera).to_vec()).reshape([4, 4])?,
    )?;
    Ok(d)
}

/// Reports a build's progress to an optional Python callable `(stage, done, total)` and
/// watches for Ctrl-C; either's exception stops the build and is raised after it.
struct PyProgress {
    callback: Option<Py<PyAny>>,
    counts: std::sync::Mutex<(u64, u64)>,
    error: std::sync::Mutex<Option<PyErr>>,
    stop: Arc<std::sync::atomic::AtomicBool>,
}

impl PyProgress {
    fn report(&self, stage: graspmatch_pipeline::Stage, done: u64, total: u64) {
        Python::attach(|py| {
            let r = py.check_signals().and_then(|()| match &self.callback {
                Some(cb) => cb.call1(py, (stage.name(), done, total)).map(|_| ()),
                None => Ok(()),
            });
            if let Err(e) = r {
                if let Ok(mut slot) = self.error.lock() {
                    slot.get_or_insert(e);
                }
                self.stop.store(true, std::sync::atomic::Ordering::SeqCst);
            }
        });
    }
}

impl graspmatch_pipeline::Progress for PyProgress {
    fn begin(&self, stage: graspmatch_pipeline::Stage, total: u64) {
        if let Ok(mut c) = self.counts.lock() {
            *c = (0, total);
        }
        self.report(stage, 0, total);
    }

    fn step(&self, stage: graspmatch_pipeline::Stage, _what: Option<&str>) {
        let (done, total) = match self.counts.lock() {
            Ok(mut c) => {
                c.0 += 1;
                *c
            }
            Err(_) => return,
        };
        self.report(stage, done, total);
    }
}

/// Builds a database from object meshes (files or folders of .stl/.obj/.ply, metres
/// unless `scale` says otherwise) and writes it to `out`, as `graspmatch build-db` does.
/// `gripper` is a preset name (`pr2`, `franka`, `robotiq-2f85`) or a dict of dimensions
/// (INTERFACE.md); `labels` is `"metric"`, `"physics"` or `"both"`; `progress`, if given,
/// is called as `progress(stage, done, total)`. Returns a dict: `grids`, `objects` (a list
/// of dicts: name, good, bad, colliding, candidates, held) and `skipped` (name, why).
/// Ctrl-C or an exception raised by `progress` stops the build and nothing is written.
#[pyfunction]
#[pyo3(signature = (meshes, out, *, gripper=None, labels="metric", preset=None, seed=1, scale=1.0, progress=None))]
#[allow(clippy::too_many_arguments)]
fn build_database<'py>(
    py: Python<'py>,
    meshes: Vec<PathBuf>,
    out: PathBuf,
    gripper: Option<&Bound<'py, PyAny>>,
    labels: &str,
    preset: Option<&str>,
    seed: u64,
    scale: f32,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    use graspmatch_pipeline::{BuildRequest, Labels};
    let gripper = match gripper {
        None => graspmatch_core::Gripper::pr2(),
        Some(g) => match g.extract::<String>() {
            Ok(name) => graspmatch_core::Gripper::preset(&name).ok_or_else(|| {
                value_error(format!(
                    "unknown gripper '{name}' (known: {})",
                    graspmatch_core::Gripper::preset_names().join(", ")
                ))
            })?,
            Err(_) => {
                let json: String = py
                    .import("json")?
                    .call_method1("dumps", (g,))
                    .and_then(|j| j.extract())
                    .map_err(|e| value_error(format!("gripper: {e}")))?;
                serde_json::from_str(&json)
                    .map_err(|e| value_error(format!("gripper: not a gripper ({e})")))?
            }
        },
    };
    gripper.validate().map_err(value_error)?;
    let labels = match labels {
        "metric" => Labels::Metric,
        "physics" => Labels::Physics,
        "both" => Labels::Both,
        other => {
            return Err(value_error(format!(
                "unknown labels '{other}' (known: metric, physics, both)"
            )));
        }
    };
    let config =
        graspmatch_pipeline::settings::preset(preset.unwrap_or(graspmatch_core::DEFAULT_PRESET))
            .map_err(pipeline_error)?;
    let files = graspmatch_pipeline::build::collect_meshes(&meshes).map_err(pipeline_error)?;
    let physics = (labels != Labels::Metric).then(graspmatch_physics::PhysicsParams::default);
    let req = BuildRequest {
        files,
        out,
        gripper,
        config,
        dataset: graspmatch_geometry::dataset::DatasetParams::default(),
        labels,
        physics,
        scale,
        seed,
        score: None,
        shard: None,
    };
    let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
    let reporter = PyProgress {
        callback: progress,
        counts: std::sync::Mutex::new((0, 0)),
        error: std::sync::Mutex::new(None),
        stop: stop.clone(),
    };
    let r = py.detach(|| graspmatch_pipeline::build_database(&req, &reporter, &stop));
    if let Some(e) = reporter.error.lock().ok().and_then(|mut e| e.take()) {
        return Err(e);
    }
    let r = r.map_err(pipeline_error)?;
    let d = PyDict::new(py);
    d.set_item("grids", r.grids)?;
    let objects = PyList::empty(py);
    for o in &r.objects {
        let od = PyDict::new(py);
        od.set_item("name", &o.name)?;
        od.set_item("good", o.good)?;
        od.set_item("bad", o.bad)?;
        od.set_item("colliding", o.colliding)?;
        od.set_item("candidates", o.candidates)?;
        od.set_item("held", o.held)?;
        objects.append(od)?;
    }
    d.set_item("objects", objects)?;
    d.set_item("skipped", r.skipped.clone())?;
    Ok(d)
}

/// The native module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyDatabase>()?;
    m.add_class::<PyEvaluator>()?;
    m.add_function(wrap_pyfunction!(extract_grid, m)?)?;
    m.add_function(wrap_pyfunction!(read_cloud, m)?)?;
    m.add_function(wrap_pyfunction!(build_database, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_depth, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
