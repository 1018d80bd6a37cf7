//! `RobotModel`: the robot's model and its dynamics on numpy arrays (Pinocchio's
//! `model`/`data` pair in one object: the workspace is allocated once, at load).

use std::path::PathBuf;
use std::sync::Arc;

use nalgebra::{DMatrix, DVector, Matrix4};
use nullspace::dynamics::{self as dyn_, Data};
use nullspace::model::{MeshPaths, RobotModel as Model};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use crate::arrays::{mat_out, read_into, vec_out};
use crate::errors::{self, ModelError};

/// A robot's model: the chain from the URDF's root link to a tip link, with its dynamics.
///
/// ``q``, ``v``, ``a`` are numpy arrays (or sequences) of ``nv`` values. Jacobians are
/// 6 × nv, rows linear then angular, at the frame's origin with axes of the root frame
/// (Pinocchio's ``LOCAL_WORLD_ALIGNED``).
///
/// >>> model = nullspace.RobotModel.from_urdf("robots/lwr4.urdf", "tool")
/// >>> model.nv
/// 7
#[pyclass(module = "nullspace", name = "RobotModel")]
pub struct RobotModel {
    pub(crate) model: Arc<Model>,
    /// Where the URDF was read from.
    pub(crate) path: PathBuf,
    data: Data,
    q: DVector<f64>,
    v: DVector<f64>,
    a: DVector<f64>,
    jac: DMatrix<f64>,
}

impl RobotModel {
    pub(crate) fn of(model: Model, path: PathBuf) -> Self {
        let n = model.nv();
        Self {
            data: Data::new(&model),
            model: Arc::new(model),
            path,
            q: DVector::zeros(n),
            v: DVector::zeros(n),
            a: DVector::zeros(n),
            jac: DMatrix::zeros(6, n),
        }
    }

    /// The frame named `frame`, or `ModelError`.
    fn frame(&self, frame: &str) -> PyResult<usize> {
        self.model.frame_id(frame).ok_or_else(|| {
            ModelError::new_err(format!(
                "{}: no frame (link) named '{frame}'",
                self.path.display()
            ))
        })
    }

    fn read_q(&mut self, q: &Bound<'_, PyAny>) -> PyResult<()> {
        read_into(q, self.q.as_mut_slice(), "q")
    }

    fn read_qv(&mut self, q: &Bound<'_, PyAny>, v: &Bound<'_, PyAny>) -> PyResult<()> {
        read_into(q, self.q.as_mut_slice(), "q")?;
        read_into(v, self.v.as_mut_slice(), "v")
    }
}

#[pymethods]
impl RobotModel {
    /// Loads the chain from the root link of the URDF at ``path`` to the link ``tip``.
    ///
    /// ``package_dirs``: folders searched for ``package://`` mesh URIs; with them the
    /// collision meshes are loaded too (a missing one is an error).
    ///
    /// Raises ``ModelError`` with the message of ``scene``/``model`` (file, link, joint).
    #[staticmethod]
    #[pyo3(signature = (path, tip, package_dirs=None))]
    fn from_urdf(path: PathBuf, tip: &str, package_dirs: Option<Vec<PathBuf>>) -> PyResult<Self> {
        let model = match package_dirs {
            None => Model::from_urdf_file(&path, tip),
            Some(dirs) => {
                let dir = path.parent().map(PathBuf::from).unwrap_or_default();
                let paths = dirs
                    .into_iter()
                    .fold(MeshPaths::new(dir), |p, d| p.package_dir(d));
                Model::from_urdf_file_with_meshes(&path, tip, &paths)
            }
        }
        .map_err(errors::model)?;
        Ok(Self::of(model, path))
    }

    /// Number of joints (degrees of freedom).
    #[getter]
    fn nv(&self) -> usize {
        self.model.nv()
    }

    /// The URDF robot name.
    #[getter]
    fn name(&self) -> String {
        self.model.name.clone()
    }

    /// The moving joints' names, root to tip.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.model.joints.iter().map(|j| j.name.clone()).collect()
    }

    /// Every frame (URDF link) name.
    #[getter]
    fn frame_names(&self) -> Vec<String> {
        self.model.frames.iter().map(|f| f.name.clone()).collect()
    }

    /// The tip link's name.
    #[getter]
    fn tip(&self) -> String {
        self.model.frames[self.model.tip].name.clone()
    }

    /// Lower position limits (nv; rad or m).
    #[getter]
    fn lower_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let v: Vec<f64> = self.model.joints.iter().map(|j| j.limits.lower).collect();
        vec_out(py, &v)
    }

    /// Upper position limits (nv).
    #[getter]
    fn upper_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let v: Vec<f64> = self.model.joints.iter().map(|j| j.limits.upper).collect();
        vec_out(py, &v)
    }

    /// Velocity limits (nv; inf where the URDF gives none).
    #[getter]
    fn velocity_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let v: Vec<f64> = self
            .model
            .joints
            .iter()
            .map(|j| j.limits.velocity)
            .collect();
        vec_out(py, &v)
    }

    /// Effort (torque or force) limits (nv; inf where the URDF gives none).
    #[getter]
    fn effort_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let v: Vec<f64> = self.model.joints.iter().map(|j| j.limits.effort).collect();
        vec_out(py, &v)
    }

    /// Gravity in the root frame (3, m/s²).
    #[getter]
    fn gravity_vector<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.model.gravity.as_slice())
    }

    /// Inverse dynamics ``τ = M(q) a + C(q, v) v + g(q)`` (RNEA), nv.
    fn rnea<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        a: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.read_qv(q, v)?;
        read_into(a, self.a.as_mut_slice(), "a")?;
        let tau = dyn_::rnea(&self.model, &mut self.data, &self.q, &self.v, &self.a);
        Ok(vec_out(py, tau.as_slice()))
    }

    /// The joint-space inertia matrix ``M(q)`` (CRBA), nv × nv, both triangles.
    fn crba<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.read_q(q)?;
        let m = dyn_::crba(&self.model, &mut self.data, &self.q);
        Ok(mat_out(py, m))
    }

    /// ``C(q, v) v + g(q)`` (nv).
    fn nonlinear_effects<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.read_qv(q, v)?;
        let h = dyn_::nonlinear_effects(&self.model, &mut self.data, &self.q, &self.v);
        Ok(vec_out(py, h.as_slice()))
    }

    /// The gravity torque ``g(q)`` (nv).
    fn gravity<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.read_q(q)?;
        let g = dyn_::gravity_torque(&self.model, &mut self.data, &self.q);
        Ok(vec_out(py, g.as_slice()))
    }

    /// The placement of ``frame`` in the root frame, a 4 × 4 homogeneous matrix
    /// (Pinocchio's ``data.oMf[id].homogeneous``).
    fn frame_pose<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        frame: &str,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let f = self.frame(frame)?;
        self.read_q(q)?;
        dyn_::forward_kinematics(&self.model, &mut self.data, &self.q);
        let h: Matrix4<f64> = self.data.frame_pose(f).to_homogeneous();
        Ok(mat_out(py, &DMatrix::from_column_slice(4, 4, h.as_slice())))
    }

    /// The geometric Jacobian (6 × nv) of the origin of ``frame``: rows linear then
    /// angular, root-frame axes (Pinocchio's ``getFrameJacobian(…, LOCAL_WORLD_ALIGNED)``).
    fn frame_jacobian<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        frame: &str,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let f = self.frame(frame)?;
        self.read_q(q)?;
        dyn_::forward_kinematics(&self.model, &mut self.data, &self.q);
        dyn_::frame_jacobian(&self.model, &self.data, f, &mut self.jac);
        Ok(mat_out(py, &self.jac))
    }

    /// ``J̇ q̇`` (6) of the origin of ``frame``: its classical acceleration at ``q̈ = 0``,
    /// linear then angular (Pinocchio's ``getFrameClassicalAcceleration(…,
    /// LOCAL_WORLD_ALIGNED)`` after ``forwardKinematics(q, v, 0)``).
    fn frame_bias_acceleration<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        frame: &str,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let f = self.frame(frame)?;
        self.read_qv(q, v)?;
        dyn_::forward_kinematics(&self.model, &mut self.data, &self.q);
        dyn_::forward_kinematics_derivatives(&self.model, &mut self.data, &self.v);
        let acc = dyn_::frame_bias_acceleration(&self.model, &self.data, f);
        Ok(vec_out(py, acc.as_slice()))
    }

    fn __repr__(&self) -> String {
        format!(
            "RobotModel('{}', nv={}, tip='{}')",
            self.path.display(),
            self.model.nv(),
            self.model.frames[self.model.tip].name
        )
    }
}
