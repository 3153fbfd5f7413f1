//! The safety filter's QP ([`crate::qp`]) solved exactly, without allocation, by the dual
//! active-set method of Goldfarb and Idnani (Math. Programming 27, 1983).
//!
//! The QP is `minimise 1/2 x^T G x + c^T x subject to n_j . x >= b_j` with a diagonal `G`:
//! `1` on the torques, `rho` on the tilt rows' violation `d` when relaxed, and `0` on the soft
//! rows' slack `e` (whose cost `w e` is linear, [`crate::qp`]).
//!
//! **The dual method** needs a positive `G`, so it runs with [`SEARCH_CURVATURE`] in place of
//! the zeros: from the unconstrained minimum it adds the most violated row, stepping along the
//! direction that keeps the active rows tight and dropping an active row whose multiplier
//! would turn negative, until every row holds ([`ActiveSet::search`]). Every iterate satisfies
//! stationarity `G x + c = N_A u` with `u >= 0`, so the last one meets the KKT conditions of
//! that QP. It ends in finitely many steps (the dual objective rises at each); a cap guards
//! rounding.
//!
//! **The exact answer.** On the active rows `A` it found, the KKT system of the QP itself
//! (`G` with its zeros) is solved: `G x + c = N_A u`, `N_A^T x = b_A` ([`ActiveSet::polish`]).
//! If its `x` meets every row and its `u` is non-negative, the KKT conditions hold, which for a
//! convex QP makes `x` a minimiser: the answer is exact (to rounding), not an interior-point
//! approximation. Otherwise, or when the rows cannot all hold, it returns `None` and the filter
//! asks Clarabel, which also decides infeasibility.

/// The most variables: the three torques, the tilt rows' violation and the soft rows' slack.
pub const MAX_DIM: usize = 5;

/// The curvature the dual method's search puts where `G` has a zero.
pub const SEARCH_CURVATURE: f64 = 1e-6;

/// One row `n . x >= b`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Row {
    /// Coefficients of the variables.
    pub n: [f64; MAX_DIM],
    /// The right-hand side.
    pub b: f64,
}

/// The most rows the dual method adds or drops before it gives up (rounding).
const MAX_STEPS: usize = 64;

/// A row holds when `n . x >= b - HOLDS * (1 + |b|)`.
const HOLDS: f64 = 1e-9;

/// A solver for one QP's shape (its variables and rows), its buffers allocated once.
#[derive(Clone, Debug)]
pub struct ActiveSet {
    /// How many variables.
    dim: usize,
    /// `G`'s diagonal.
    g: [f64; MAX_DIM],
    /// The inverse of the search's diagonal (`G` with its zeros raised).
    g_inv: [f64; MAX_DIM],
    /// The linear cost `c`, overwritten before each solve.
    pub c: [f64; MAX_DIM],
    /// The rows, overwritten before each solve.
    pub rows: Vec<Row>,
    x: [f64; MAX_DIM],
    active: [usize; MAX_DIM],
    u: [f64; MAX_DIM],
    count: usize,
    /// The multipliers of the last answer in row order.
    pub z: Vec<f64>,
}

/// How far `x` moves and the active multipliers change per unit of the entering row's
/// multiplier.
struct Direction {
    x: [f64; MAX_DIM],
    u: [f64; MAX_DIM],
}

impl ActiveSet {
    /// A solver for `rows` rows in `g.len()` variables with `G = diag(g)` (non-negative).
    pub fn new(g: &[f64], rows: usize) -> Self {
        let (mut diagonal, mut g_inv) = ([0.0; MAX_DIM], [0.0; MAX_DIM]);
        for (k, &gk) in g.iter().enumerate() {
            diagonal[k] = gk;
            g_inv[k] = 1.0 / gk.max(SEARCH_CURVATURE);
        }
        Self {
            dim: g.len(),
            g: diagonal,
            g_inv,
            c: [0.0; MAX_DIM],
            rows: vec![Row::default(); rows],
            x: [0.0; MAX_DIM],
            active: [0; MAX_DIM],
            u: [0.0; MAX_DIM],
            count: 0,
            z: vec![0.0; rows],
        }
    }

    /// The minimiser of the QP on the current `c` and rows, its multipliers in
    /// [`ActiveSet::z`]; `None` when not found (module doc).
    pub fn solve(&mut self) -> Option<[f64; MAX_DIM]> {
        if !self.search() {
            return None;
        }
        if self.g[..self.dim].iter().any(|&g| g == 0.0) && !self.polish() {
            return None;
        }
        let x = self.x;
        let holds = |r: &Row| dot(&r.n, &x) >= r.b - HOLDS * (1.0 + r.b.abs());
        if !self.rows.iter().all(holds) || self.u[..self.count].iter().any(|&u| u < 0.0) {
            return None;
        }
        self.z.fill(0.0);
        for i in 0..self.count {
            self.z[self.active[i]] = self.u[i];
        }
        Some(self.x)
    }

    /// The dual method on the search's QP; whether it found its minimiser (then in `x`, its
    /// active rows and multipliers in `active`, `u`).
    fn search(&mut self) -> bool {
        for k in 0..MAX_DIM {
            self.x[k] = -self.g_inv[k] * self.c[k];
        }
        self.count = 0;
        for _ in 0..MAX_STEPS {
            // The most violated row.
            let mut entering = None;
            let mut worst = 0.0;
            for (j, r) in self.rows.iter().enumerate() {
                let s = dot(&r.n, &self.x) - r.b;
                if s < -HOLDS * (1.0 + r.b.abs())
                    && s < worst
                    && !self.active[..self.count].contains(&j)
                {
                    worst = s;
                    entering = Some(j);
                }
            }
            let Some(p) = entering else { return true };
            if !self.add(p) {
                return false;
            }
        }
        false
    }

    /// Adds row `p` to the active set, dropping rows whose multipliers reach 0 on the way;
    /// `false` when the rows cannot all hold (infeasible) or on the cap.
    fn add(&mut self, p: usize) -> bool {
        let Row { n, b } = self.rows[p];
        let mut up = 0.0;
        for _ in 0..MAX_STEPS {
            let Some(dir) = self.direction(&n) else { return false };
            // The dual step that drops an active row, the primal one that makes row p tight.
            let mut partial = f64::INFINITY;
            let mut leaving = 0;
            for i in 0..self.count {
                if dir.u[i] > 0.0 && self.u[i] / dir.u[i] < partial {
                    partial = self.u[i] / dir.u[i];
                    leaving = i;
                }
            }
            let curvature = dot(&dir.x, &n);
            let s = dot(&n, &self.x) - b;
            let full = if curvature > 1e-14 * self.scaled_dot(&n, &n) {
                -s / curvature
            } else {
                f64::INFINITY
            };
            let t = partial.min(full);
            if !t.is_finite() {
                return false;
            }
            if full.is_finite() {
                for (xi, dxi) in self.x.iter_mut().zip(&dir.x) {
                    *xi += t * dxi;
                }
            }
            for i in 0..self.count {
                self.u[i] -= t * dir.u[i];
            }
            up += t;
            if full <= partial {
                if self.count == MAX_DIM {
                    return false;
                }
                self.active[self.count] = p;
                self.u[self.count] = up;
                self.count += 1;
                return true;
            }
            self.count -= 1;
            self.active[leaving] = self.active[self.count];
            self.u[leaving] = self.u[self.count];
        }
        false
    }

    /// The step per unit multiplier of a row with coefficients `n` entering the active set:
    /// `u = (N^T G^-1 N)^-1 N^T G^-1 n` and `x = G^-1 (n - N u)`; `None` if the active rows'
    /// Gram matrix is singular.
    fn direction(&self, n: &[f64; MAX_DIM]) -> Option<Direction> {
        let mut gram = [[0.0; KKT]; KKT];
        let mut rhs = [0.0; KKT];
        for i in 0..self.count {
            let ni = &self.rows[self.active[i]].n;
            for j in 0..self.count {
                gram[i][j] = self.scaled_dot(ni, &self.rows[self.active[j]].n);
            }
            rhs[i] = self.scaled_dot(ni, n);
        }
        let y = solve_small(gram, rhs, self.count)?;
        let mut u = [0.0; MAX_DIM];
        u.copy_from_slice(&y[..MAX_DIM]);
        let mut x = [0.0; MAX_DIM];
        for (k, xk) in x.iter_mut().enumerate().take(self.dim) {
            let mut v = n[k];
            for i in 0..self.count {
                v -= self.rows[self.active[i]].n[k] * u[i];
            }
            *xk = self.g_inv[k] * v;
        }
        Some(Direction { x, u })
    }

    /// `a^T G^-1 b` with the search's `G`.
    fn scaled_dot(&self, a: &[f64; MAX_DIM], b: &[f64; MAX_DIM]) -> f64 {
        (0..self.dim).map(|k| a[k] * self.g_inv[k] * b[k]).sum()
    }

    /// Solves the QP's own KKT system on the search's active rows into `x`, `u`:
    /// `G x - N_A u = -c`, `N_A^T x = b_A`; `false` if it is singular.
    fn polish(&mut self) -> bool {
        let (dim, count) = (self.dim, self.count);
        let mut kkt = [[0.0; KKT]; KKT];
        let mut rhs = [0.0; KKT];
        for k in 0..dim {
            kkt[k][k] = self.g[k];
            rhs[k] = -self.c[k];
        }
        for i in 0..count {
            let row = &self.rows[self.active[i]];
            for k in 0..dim {
                kkt[k][dim + i] = -row.n[k];
                kkt[dim + i][k] = row.n[k];
            }
            rhs[dim + i] = row.b;
        }
        let Some(y) = solve_small(kkt, rhs, dim + count) else { return false };
        self.x[..dim].copy_from_slice(&y[..dim]);
        self.u[..count].copy_from_slice(&y[dim..dim + count]);
        true
    }
}

/// The largest KKT system: every variable and as many active rows.
const KKT: usize = 2 * MAX_DIM;

fn dot(a: &[f64; MAX_DIM], b: &[f64; MAX_DIM]) -> f64 {
    a.iter().zip(b).map(|(a, b)| a * b).sum()
}

/// Solves the leading `size x size` system `m y = rhs` by Gaussian elimination with partial
/// pivoting; `None` if it is singular.
fn solve_small(mut m: [[f64; KKT]; KKT], mut rhs: [f64; KKT], size: usize) -> Option<[f64; KKT]> {
    let scale = (0..size)
        .flat_map(|i| (0..size).map(move |j| (i, j)))
        .map(|(i, j)| m[i][j].abs())
        .fold(0.0, f64::max);
    for col in 0..size {
        let pivot = (col..size).max_by(|&a, &b| m[a][col].abs().total_cmp(&m[b][col].abs()))?;
        if m[pivot][col].abs() <= 1e-13 * scale {
            return None;
        }
        m.swap(col, pivot);
        rhs.swap(col, pivot);
        for r in col + 1..size {
            let f = m[r][col] / m[col][col];
            for c in col..size {
                m[r][c] -= f * m[col][c];
            }
            rhs[r] -= f * rhs[col];
        }
    }
    let mut y = [0.0; KKT];
    for r in (0..size).rev() {
        let tail: f64 = (r + 1..size).map(|c| m[r][c] * y[c]).sum();
        y[r] = (rhs[r] - tail) / m[r][r];
    }
    Some(y)
}
