//! `ballbot.model`: the robot's model in Python, the same Rust code as `ballbot model` (the
//! `model` crate and the `controller` crate's yaw design), NumPy in and out.

use nalgebra::{DMatrix, Vector3, Vector5};
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::{PyAttributeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{floats, matrix, rows, vector};
use model::eom::{Dynamics, State};
use model::planar::{PlanarModel, Plane, YawModel};

/// The robot's physical parameters (paper Table 1, SI units, angles in degrees):
/// ``Params()`` is Table 1 and ``Params(m_a=5.5, l=0.6)`` overrides fields by their names in a
/// scenario's ``[params]`` (``m_a``, ``j_ax``, ``j_ay``, ``j_az``, ``m_b``, ``j_b``, ``r_b``,
/// ``j_w``, ``r_w``, ``l``, ``alpha_deg``, ``beta_deg``, ``g``). An unknown name is a TypeError,
/// an impossible value a ValueError naming the field. Read a field as an attribute
/// (``p.m_a``); ``p.to_dict()`` has them all.
#[pyclass(frozen, eq, from_py_object, module = "ballbot.model", name = "Params")]
#[derive(Clone, Copy, PartialEq)]
pub struct Params(pub model::Params);

impl Params {
    fn table(&self) -> toml::Table {
        toml::Table::try_from(self.0).expect("Params is a table of floats")
    }
}

#[pymethods]
impl Params {
    #[new]
    #[pyo3(signature = (**fields))]
    fn new(fields: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut table = toml::Table::new();
        for (name, value) in fields.into_iter().flatten() {
            let name: String = name.extract()?;
            let value: f64 = value
                .extract()
                .map_err(|_| PyTypeError::new_err(format!("Params: `{name}` must be a number")))?;
            table.insert(name, toml::Value::Float(value));
        }
        let params: model::Params =
            toml::Value::Table(table).try_into().map_err(|e: toml::de::Error| {
                PyTypeError::new_err(format!("Params: {}", e.message()))
            })?;
        params.validate().map_err(|e| PyValueError::new_err(format!("Params: {e}")))?;
        Ok(Self(params))
    }

    fn __getattr__(&self, name: &str) -> PyResult<f64> {
        self.table()
            .get(name)
            .and_then(toml::Value::as_float)
            .ok_or_else(|| PyAttributeError::new_err(format!("Params has no field `{name}`")))
    }

    /// Every field by name (in alphabetical order).
    #[pyo3(name = "to_dict")]
    fn as_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let dict = PyDict::new(py);
        for (name, value) in self.table() {
            dict.set_item(name, value.as_float())?;
        }
        Ok(dict)
    }

    fn __repr__(&self) -> String {
        let fields: Vec<String> = self
            .table()
            .iter()
            .map(|(name, value)| format!("{name}={}", value.as_float().unwrap_or(f64::NAN)))
            .collect();
        format!("Params({})", fields.join(", "))
    }
}

fn state(q: &Bound<'_, PyAny>, dq: &Bound<'_, PyAny>) -> PyResult<State> {
    Ok(State { q: Vector5::from(floats::<5>(q, "q")?), dq: Vector5::from(floats::<5>(dq, "dq")?) })
}

/// `M`, `N` and `J` of the robot `p` at configuration `q` at rest.
fn terms_at(p: &Params, q: &Bound<'_, PyAny>) -> PyResult<model::eom::Terms> {
    let s = State { q: Vector5::from(floats::<5>(q, "q")?), dq: Vector5::zeros() };
    Ok(Dynamics::new(&p.0).terms(&s))
}

/// Mass matrix ``M(q)`` of ``M q'' + N(q, q') = J(q)^T tau`` (Eq. 9), shape (5, 5), for
/// ``q = [x, y, phi_x, phi_y, phi_z]``.
#[pyfunction]
pub fn mass_matrix<'py>(
    py: Python<'py>,
    p: &Params,
    q: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    Ok(rows(py, &terms_at(p, q)?.m))
}

/// ``N(q, q')`` of Eq. 9: Coriolis, centrifugal and gravity terms, shape (5,).
#[pyfunction]
pub fn nonlinear<'py>(
    py: Python<'py>,
    p: &Params,
    q: &Bound<'py, PyAny>,
    dq: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    Ok(vector(py, Dynamics::new(&p.0).terms(&state(q, dq)?).n.as_slice()))
}

/// ``J(q)`` of Eq. 8-9, shape (3, 5): wheel speeds ``xi' = J q'``; the wheel torques ``tau``
/// act as the generalised force ``J^T tau``.
#[pyfunction]
pub fn input_matrix<'py>(
    py: Python<'py>,
    p: &Params,
    q: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    Ok(rows(py, &terms_at(p, q)?.j))
}

/// Accelerations ``q'' = M^-1 (J^T tau - N)`` (Eq. 9) for wheel torques ``tau`` [N m],
/// shape (5,).
#[pyfunction]
pub fn qdd<'py>(
    py: Python<'py>,
    p: &Params,
    q: &Bound<'py, PyAny>,
    dq: &Bound<'py, PyAny>,
    tau: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let tau = Vector3::from(floats::<3>(tau, "tau")?);
    let a = Dynamics::new(&p.0).acceleration(&state(q, dq)?, &tau, &Vector5::zeros());
    Ok(vector(py, a.as_slice()))
}

/// Total mechanical energy ``T + V`` (Eq. 5-7) [J].
#[pyfunction]
pub fn energy(p: &Params, q: &Bound<'_, PyAny>, dq: &Bound<'_, PyAny>) -> PyResult<f64> {
    Ok(Dynamics::new(&p.0).energy(&state(q, dq)?))
}

/// ``Omega`` (Eq. 13), shape (3, 3): wheel torques ``tau = Omega @ tau_v``.
#[pyfunction]
pub fn omega<'py>(py: Python<'py>, p: &Params) -> Bound<'py, PyArray2<f64>> {
    rows(py, &model::omega::omega(&p.0))
}

/// The 3D model linearised at upright rest: ``x' = A x + B tau`` with
/// ``x = [q, q']`` and wheel torques ``tau`` (Eq. 97), ``(A (10, 10), B (10, 3))``.
#[pyfunction]
pub fn linearize_upright<'py>(
    py: Python<'py>,
    p: &Params,
) -> (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>) {
    let (a, b) = model::linear::linearize_upright(&p.0);
    (rows(py, &a), rows(py, &b))
}

/// The LQR gain ``K`` minimising ``int x^T Q x + u^T R u`` for ``x' = A x + B u``
/// (``u = -K x``, Eq. 98), shape (m, n): the continuous Riccati equation solved by the
/// `model` crate. A ValueError says why it has no solution.
#[pyfunction]
#[pyo3(name = "lqr")]
pub fn lqr_gain<'py>(
    py: Python<'py>,
    a: &Bound<'py, PyAny>,
    b: &Bound<'py, PyAny>,
    q: &Bound<'py, PyAny>,
    r: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (a, b, q, r) = (matrix(a, "A")?, matrix(b, "B")?, matrix(q, "Q")?, matrix(r, "R")?);
    let (n, m) = (a.nrows(), b.ncols());
    for (what, x, shape) in
        [("A", &a, (n, n)), ("B", &b, (n, m)), ("Q", &q, (n, n)), ("R", &r, (m, m))]
    {
        if x.shape() != shape {
            return Err(PyValueError::new_err(format!(
                "lqr: {what} must have shape {shape:?}, got {:?}",
                x.shape()
            )));
        }
    }
    let k: DMatrix<f64> = model::riccati::lqr(&a, &b, &q, &r)
        .map_err(|e| PyValueError::new_err(format!("lqr: {e}")))?;
    Ok(rows(py, &k))
}

/// `(M, N, J)` of a planar model as arrays.
type PlanarArrays<'py> =
    (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// The planar model of the ``"xz"`` (x, phi_y; driven by tau_y, Eq. 17) or ``"yz"`` plane
/// (y, phi_x; driven by tau_x, Eq. 19) at tilt ``phi`` and tilt rate ``dphi``:
/// ``M [pos'', phi''] + N = J u``, as ``(M (2, 2), N (2,), J (2,))``.
#[pyfunction]
#[pyo3(signature = (p, plane, phi = 0.0, dphi = 0.0))]
pub fn planar<'py>(
    py: Python<'py>,
    p: &Params,
    plane: &str,
    phi: f64,
    dphi: f64,
) -> PyResult<PlanarArrays<'py>> {
    let plane = match plane {
        "xz" => Plane::Xz,
        "yz" => Plane::Yz,
        other => {
            return Err(PyValueError::new_err(format!(
                "planar: plane must be \"xz\" or \"yz\", got {other:?}"
            )));
        }
    };
    let m = PlanarModel::at(&p.0, plane, phi, dphi);
    Ok((rows(py, &m.m), vector(py, m.n.as_slice()), vector(py, m.j.as_slice())))
}

/// The yaw plane ``I_z phi_z'' = b_z tau_z`` (Eq. 20), as ``(I_z, b_z)``.
#[pyfunction]
pub fn yaw_model(p: &Params) -> (f64, f64) {
    let yaw = YawModel::new(&p.0);
    (yaw.inertia, yaw.gain)
}

/// The LQG yaw design (paper Section 3.4, Eq. 79-81) of the built-in laws: the LQR gain
/// ``K = [K1, K2]`` on ``[phi_z, phi_z']`` for weights ``Q = diag(q)``, ``R = r`` (paper
/// ``(0.7, 0.7)``, 0.01) and the input gain ``b`` of ``phi_z'' = b tau_z``, as ``(K (2,), b)``.
/// The law is ``tau_z = -K1 (e + w) - K2 e' + phi_zr'' / b`` with ``w' = k_i e``; a ValueError
/// if that loop is unstable when sampled at ``period`` [s].
#[pyfunction]
#[pyo3(signature = (p, q = (0.7, 0.7), r = 0.01, k_i = 30.0, period = 1e-3))]
pub fn yaw_lqg<'py>(
    py: Python<'py>,
    p: &Params,
    q: (f64, f64),
    r: f64,
    k_i: f64,
    period: f64,
) -> PyResult<(Bound<'py, PyArray1<f64>>, f64)> {
    let gains = controller::config::YawGains { q: [q.0, q.1], r, k_i };
    let yaw = controller::yaw::LqgYaw::new(&p.0, &gains, period)
        .map_err(|e| PyValueError::new_err(format!("yaw_lqg: {e}")))?;
    Ok((vector(py, &yaw.gain()), yaw.input_gain()))
}

/// The submodule `ballbot._ballbot.model` (re-exported as `ballbot.model`).
pub fn module<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyModule>> {
    let m = PyModule::new(py, "model")?;
    m.add_class::<Params>()?;
    m.add_function(wrap_pyfunction!(mass_matrix, &m)?)?;
    m.add_function(wrap_pyfunction!(nonlinear, &m)?)?;
    m.add_function(wrap_pyfunction!(input_matrix, &m)?)?;
    m.add_function(wrap_pyfunction!(qdd, &m)?)?;
    m.add_function(wrap_pyfunction!(energy, &m)?)?;
    m.add_function(wrap_pyfunction!(omega, &m)?)?;
    m.add_function(wrap_pyfunction!(linearize_upright, &m)?)?;
    m.add_function(wrap_pyfunction!(lqr_gain, &m)?)?;
    m.add_function(wrap_pyfunction!(planar, &m)?)?;
    m.add_function(wrap_pyfunction!(yaw_model, &m)?)?;
    m.add_function(wrap_pyfunction!(yaw_lqg, &m)?)?;
    Ok(m)
}
