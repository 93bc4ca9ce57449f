//! Hairer's DOP853: an explicit Runge–Kutta method of order 8 (12 stages, the last one FSAL),
//! with the combined 5th/3rd-order error estimator and the 7th-order dense output of three
//! extra stages (Hairer, Nørsett & Wanner, *Solving ODEs I*, II.10; Hairer's `dop853.f`).
//!
//! The coefficients are those of SciPy's `scipy/integrate/_ivp/dop853_coefficients.py`
//! (scipy/scipy, commit 3dbf660a919b1479cdf30d533176053b428d08d3), which transcribes
//! `dop853.f`; the error norm, the controller (exponent 1/8, SciPy's safety 0.9 and factors
//! 0.2 / 10) and the starting step (order 7 estimator, h₁ ∝ (0.01/max(d₁, d₂))^(1/8)) are SciPy's
//! `DOP853`, so step counts compare with `solve_ivp(method="DOP853")`. The dense output's three
//! extra stages are evaluated only for accepted steps that contain an output time strictly
//! inside them (never for `Output::Steps`).

// The coefficients keep the 30 digits of the source they are copied from (each rounds to the
// nearest f64, as in SciPy).
#![allow(clippy::excessive_precision)]

use super::common::{
    accept_factor, check_underflow, combine_on, min_step, nonzero_count, nonzero_terms, pass_on,
    reject_factor, reserve_step_output, scaled_sum_of_squares, stage_isa, start, step_end,
    usable_stops, Start,
};
use super::{
    Failure, FailureKind, Method, OdeState, OdeSystem, Options, Output, Progress, Solution, Stats,
};
use crate::error::Result;
use crate::isa::Isa;

/// Stages of one step (k_0 = f(t, y) .. k_11), plus k_12 = f(t_new, y_new).
const STAGES: usize = 12;
/// All stages with the three of the dense output.
const STAGES_EXTENDED: usize = 16;

/// Nodes c_i.
const C: [f64; 16] = [
    0.0,
    0.526001519587677318785587544488e-01,
    0.789002279381515978178381316732e-01,
    0.118350341907227396726757197510,
    0.281649658092772603273242802490,
    0.333333333333333333333333333333,
    0.25,
    0.307692307692307692307692307692,
    0.651282051282051282051282051282,
    0.6,
    0.857142857142857142857142857142,
    1.0,
    1.0,
    0.1,
    0.2,
    0.777777777777777777777777777778,
];
/// Stage coefficients a_ij (rows 0..12: the method, row 12 = the weights B; rows 13..15: the
/// three extra stages of the dense output).
const A: [[f64; 16]; 16] = [
    [
        0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    ],
    [
        5.26001519587677318785587544488e-2,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        1.97250569845378994544595329183e-2,
        5.91751709536136983633785987549e-2,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        2.95875854768068491816892993775e-2,
        0.0,
        8.87627564304205475450678981324e-2,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        2.41365134159266685502369798665e-1,
        0.0,
        -8.84549479328286085344864962717e-1,
        9.24834003261792003115737966543e-1,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        3.7037037037037037037037037037e-2,
        0.0,
        0.0,
        1.70828608729473871279604482173e-1,
        1.25467687566822425016691814123e-1,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        3.7109375e-2,
        0.0,
        0.0,
        1.70252211019544039314978060272e-1,
        6.02165389804559606850219397283e-2,
        -1.7578125e-2,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        3.70920001185047927108779319836e-2,
        0.0,
        0.0,
        1.70383925712239993810214054705e-1,
        1.07262030446373284651809199168e-1,
        -1.53194377486244017527936158236e-2,
        8.27378916381402288758473766002e-3,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        6.24110958716075717114429577812e-1,
        0.0,
        0.0,
        -3.36089262944694129406857109825,
        -8.68219346841726006818189891453e-1,
        2.75920996994467083049415600797e1,
        2.01540675504778934086186788979e1,
        -4.34898841810699588477366255144e1,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        4.77662536438264365890433908527e-1,
        0.0,
        0.0,
        -2.48811461997166764192642586468,
        -5.90290826836842996371446475743e-1,
        2.12300514481811942347288949897e1,
        1.52792336328824235832596922938e1,
        -3.32882109689848629194453265587e1,
        -2.03312017085086261358222928593e-2,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        -9.3714243008598732571704021658e-1,
        0.0,
        0.0,
        5.18637242884406370830023853209,
        1.09143734899672957818500254654,
        -8.14978701074692612513997267357,
        -1.85200656599969598641566180701e1,
        2.27394870993505042818970056734e1,
        2.49360555267965238987089396762,
        -3.0467644718982195003823669022,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        2.27331014751653820792359768449,
        0.0,
        0.0,
        -1.05344954667372501984066689879e1,
        -2.00087205822486249909675718444,
        -1.79589318631187989172765950534e1,
        2.79488845294199600508499808837e1,
        -2.85899827713502369474065508674,
        -8.87285693353062954433549289258,
        1.23605671757943030647266201528e1,
        6.43392746015763530355970484046e-1,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        5.42937341165687622380535766363e-2,
        0.0,
        0.0,
        0.0,
        0.0,
        4.45031289275240888144113950566,
        1.89151789931450038304281599044,
        -5.8012039600105847814672114227,
        3.1116436695781989440891606237e-1,
        -1.52160949662516078556178806805e-1,
        2.01365400804030348374776537501e-1,
        4.47106157277725905176885569043e-2,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        5.61675022830479523392909219681e-2,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        2.53500210216624811088794765333e-1,
        -2.46239037470802489917441475441e-1,
        -1.24191423263816360469010140626e-1,
        1.5329179827876569731206322685e-1,
        8.20105229563468988491666602057e-3,
        7.56789766054569976138603589584e-3,
        -8.298e-3,
        0.0,
        0.0,
        0.0,
    ],
    [
        3.18346481635021405060768473261e-2,
        0.0,
        0.0,
        0.0,
        0.0,
        2.83009096723667755288322961402e-2,
        5.35419883074385676223797384372e-2,
        -5.49237485713909884646569340306e-2,
        0.0,
        0.0,
        -1.08347328697249322858509316994e-4,
        3.82571090835658412954920192323e-4,
        -3.40465008687404560802977114492e-4,
        1.41312443674632500278074618366e-1,
        0.0,
        0.0,
    ],
    [
        -4.28896301583791923408573538692e-1,
        0.0,
        0.0,
        0.0,
        0.0,
        -4.69762141536116384314449447206,
        7.68342119606259904184240953878,
        4.06898981839711007970213554331,
        3.56727187455281109270669543021e-1,
        0.0,
        0.0,
        0.0,
        -1.39902416515901462129418009734e-3,
        2.9475147891527723389556272149,
        -9.15095847217987001081870187138,
        0.0,
    ],
];
/// The number of nonzero weights of each row of [`A`] (stage s sums over them).
const NONZERO: [usize; STAGES_EXTENDED] = {
    let mut counts = [0; STAGES_EXTENDED];
    let mut s = 0;
    while s < STAGES_EXTENDED {
        counts[s] = nonzero_count(&A[s]);
        s += 1;
    }
    counts
};

/// The 5th-order error weights (on k_0..k_12).
const E5: [f64; 13] = [
    0.1312004499419488073250102996e-1,
    0.0,
    0.0,
    0.0,
    0.0,
    -0.1225156446376204440720569753e+1,
    -0.4957589496572501915214079952,
    0.1664377182454986536961530415e+1,
    -0.3503288487499736816886487290,
    0.3341791187130174790297318841,
    0.8192320648511571246570742613e-1,
    -0.2235530786388629525884427845e-1,
    0.0,
];
/// The 3rd-order error weights E3 = B − B̂₃ (on k_0..k_12).
const E3: [f64; 13] = [
    A[12][0] - 0.244094488188976377952755905512,
    A[12][1],
    A[12][2],
    A[12][3],
    A[12][4],
    A[12][5],
    A[12][6],
    A[12][7],
    A[12][8] - 0.733846688281611857341361741547,
    A[12][9],
    A[12][10],
    A[12][11] - 0.220588235294117647058823529412e-1,
    0.0,
];
/// Rows 4..7 of the dense-output coefficients (on k_0..k_15); rows 1..3 follow from y, y_new,
/// f(t, y) and f(t_new, y_new).
const D: [[f64; 16]; 4] = [
    [
        -0.84289382761090128651353491142e+1,
        0.0,
        0.0,
        0.0,
        0.0,
        0.56671495351937776962531783590,
        -0.30689499459498916912797304727e+1,
        0.23846676565120698287728149680e+1,
        0.21170345824450282767155149946e+1,
        -0.87139158377797299206789907490,
        0.22404374302607882758541771650e+1,
        0.63157877876946881815570249290,
        -0.88990336451333310820698117400e-1,
        0.18148505520854727256656404962e+2,
        -0.91946323924783554000451984436e+1,
        -0.44360363875948939664310572000e+1,
    ],
    [
        0.10427508642579134603413151009e+2,
        0.0,
        0.0,
        0.0,
        0.0,
        0.24228349177525818288430175319e+3,
        0.16520045171727028198505394887e+3,
        -0.37454675472269020279518312152e+3,
        -0.22113666853125306036270938578e+2,
        0.77334326684722638389603898808e+1,
        -0.30674084731089398182061213626e+2,
        -0.93321305264302278729567221706e+1,
        0.15697238121770843886131091075e+2,
        -0.31139403219565177677282850411e+2,
        -0.93529243588444783865713862664e+1,
        0.35816841486394083752465898540e+2,
    ],
    [
        0.19985053242002433820987653617e+2,
        0.0,
        0.0,
        0.0,
        0.0,
        -0.38703730874935176555105901742e+3,
        -0.18917813819516756882830838328e+3,
        0.52780815920542364900561016686e+3,
        -0.11573902539959630126141871134e+2,
        0.68812326946963000169666922661e+1,
        -0.10006050966910838403183860980e+1,
        0.77771377980534432092869265740,
        -0.27782057523535084065932004339e+1,
        -0.60196695231264120758267380846e+2,
        0.84320405506677161018159903784e+2,
        0.11992291136182789328035130030e+2,
    ],
    [
        -0.25693933462703749003312586129e+2,
        0.0,
        0.0,
        0.0,
        0.0,
        -0.15418974869023643374053993627e+3,
        -0.23152937917604549567536039109e+3,
        0.35763911791061412378285349910e+3,
        0.93405324183624310003907691704e+2,
        -0.37458323136451633156875139351e+2,
        0.10409964950896230045147246184e+3,
        0.29840293426660503123344363579e+2,
        -0.43533456590011143754432175058e+2,
        0.96324553959188282948394950600e+2,
        -0.39177261675615439165231486172e+2,
        -0.14972683625798562581422125276e+3,
    ],
];
/// Order of the error estimator (SciPy's `error_estimator_order`); the controller exponent is
/// 1/(ORDER + 1) = 1/8, as in `dop853.f`.
const ERROR_ORDER: f64 = 7.0;

/// A resumable DOP853 integration (the same interface as [`super::Dopri5`]).
pub struct Dop853<'a, S: OdeSystem> {
    system: &'a S,
    /// The instruction set of the stage sums ([`stage_isa`]).
    isa: Isa,
    workspace: S::Workspace,
    t: f64,
    y: S::State,
    t_end: f64,
    h_abs: f64,
    previous_error: f64,
    options: Options,
    /// Stage derivatives: k[0] = f(t, y), k[1..12] the stages, k[12] = f(t_new, y_new) (FSAL),
    /// k[13..16] the dense output's extra stages.
    k: [S::State; STAGES_EXTENDED],
    y_new: S::State,
    stage: S::State,
    /// Second scratch vector (the 3rd-order error estimate).
    scratch: S::State,
    /// The dense output's coefficient vectors F_0..F_6 of the current step.
    dense: [S::State; 7],
    output: Output,
    next_output: usize,
    solution: Solution<S::State>,
    finished: bool,
    last_rejected: bool,
    stops: Vec<f64>,
    next_stop: usize,
}

impl<'a, S: OdeSystem> Dop853<'a, S> {
    /// Sets up the integration of `system` from (t0, y0) to t_end ≥ t0.
    pub fn new(
        system: &'a S,
        t0: f64,
        y0: S::State,
        t_end: f64,
        output: Output,
        options: Options,
    ) -> Result<Self> {
        let Start {
            workspace,
            f0,
            solution,
            next_output,
            h_abs,
        } = start(
            system,
            t0,
            &y0,
            t_end,
            &output,
            &options,
            Method::Dop853,
            ERROR_ORDER,
        )?;
        let k = std::array::from_fn(|_| f0.clone());
        let dense = std::array::from_fn(|_| y0.clone());
        Ok(Dop853 {
            system,
            isa: stage_isa(y0.as_slice().len()),
            workspace,
            t: t0,
            y_new: y0.clone(),
            stage: y0.clone(),
            scratch: y0.clone(),
            dense,
            y: y0,
            t_end,
            h_abs,
            previous_error: 1e-4,
            options,
            k,
            output,
            next_output,
            solution,
            finished: t_end == t0,
            last_rejected: false,
            stops: Vec::new(),
            next_stop: 0,
        })
    }

    /// Makes the steps land exactly on each of `stops` (see [`super::Dopri5::with_stops`]).
    pub fn with_stops(mut self, stops: Vec<f64>) -> Self {
        self.stops = usable_stops(stops, self.t, self.t_end);
        self.next_stop = 0;
        self
    }

    /// Current time.
    pub fn t(&self) -> f64 {
        self.t
    }

    /// Current state.
    pub fn y(&self) -> &S::State {
        &self.y
    }

    /// Counters so far.
    pub fn stats(&self) -> Stats {
        self.solution.stats
    }

    /// Takes at most `max_attempts` step attempts; returns whether it finished.
    pub fn advance(&mut self, max_attempts: usize) -> Progress {
        let mut attempts = 0;
        while !self.finished {
            if attempts >= max_attempts {
                return Progress::Paused;
            }
            attempts += 1;
            if let Err(kind) = self.attempt_step() {
                self.solution.failure = Some(Failure { kind, t: self.t });
                self.finished = true;
            }
        }
        Progress::Finished
    }

    /// The solution so far (complete once `advance` returned `Finished`).
    pub fn into_solution(self) -> Solution<S::State> {
        self.solution
    }

    /// Moves the states reported so far onto the end of `rows`, one row each (their times stay
    /// in the solution; the emptied state list keeps its room for the next ones).
    pub fn drain_states_into(&mut self, rows: &mut Vec<f64>) {
        self.solution.drain_states_into(rows);
    }

    /// One step attempt: accepted (and reported) or rejected (and the step shrunk).
    fn attempt_step(&mut self) -> Result<(), FailureKind> {
        let stats = &self.solution.stats;
        if stats.n_accepted + stats.n_rejected >= self.options.max_steps {
            return Err(FailureKind::MaxStepsExceeded {
                max_steps: self.options.max_steps,
            });
        }
        let h_abs = self.h_abs.min(self.options.max_step).max(min_step(self.t));
        let t_new = step_end(self.t, h_abs, self.t_end, &self.stops, &mut self.next_stop);
        let h = t_new - self.t;
        self.rk_stages(h, t_new);
        self.solution.stats.n_rhs_evals += STAGES;
        let error = self.error_norm(h);
        let exponent = 1.0 / (ERROR_ORDER + 1.0);
        if error < 1.0 {
            // dop853.f: expo1 = 1/8 − 0.2 β.
            let alpha = exponent - 0.2 * self.options.beta;
            let factor = accept_factor(
                error,
                alpha,
                self.previous_error,
                self.last_rejected,
                &self.options,
            );
            self.previous_error = error.max(1e-4);
            if matches!(self.output, Output::Steps) {
                let dim = self.y.as_slice().len();
                reserve_step_output(&mut self.solution, dim, self.options.max_output_values)?;
            }
            self.solution.stats.n_accepted += 1;
            self.accept(t_new, h);
            self.h_abs = h.abs() * factor;
            self.system.check(self.t, &self.y)?;
            if self.t >= self.t_end {
                self.finished = true;
            }
            self.last_rejected = false;
            Ok(())
        } else {
            self.solution.stats.n_rejected += 1;
            self.h_abs = h.abs() * reject_factor(error, exponent, &self.options);
            self.last_rejected = true;
            check_underflow(self.t, self.h_abs, error)
        }
    }

    /// Stages 1..11 and k_12 = f(t_new, y_new) (y_new = y + h Σ B_j k_j is row 12 of A);
    /// k[0] must hold f(t, y). One call per stage with its row's count of nonzero weights as a
    /// constant, so that each stage sum is one fixed-length pass with no branch on the tableau.
    fn rk_stages(&mut self, h: f64, t_new: f64) {
        self.stage::<1, { NONZERO[1] }>(h, t_new);
        self.stage::<2, { NONZERO[2] }>(h, t_new);
        self.stage::<3, { NONZERO[3] }>(h, t_new);
        self.stage::<4, { NONZERO[4] }>(h, t_new);
        self.stage::<5, { NONZERO[5] }>(h, t_new);
        self.stage::<6, { NONZERO[6] }>(h, t_new);
        self.stage::<7, { NONZERO[7] }>(h, t_new);
        self.stage::<8, { NONZERO[8] }>(h, t_new);
        self.stage::<9, { NONZERO[9] }>(h, t_new);
        self.stage::<10, { NONZERO[10] }>(h, t_new);
        self.stage::<11, { NONZERO[11] }>(h, t_new);
        self.stage::<STAGES, { NONZERO[STAGES] }>(h, t_new);
    }

    /// Stage I of the step of size h from (t, y): the combination y + h Σ_j a_Ij k_j over the
    /// M nonzero weights, in order (the sum [`combine_on`] forms), into the stage buffer (into
    /// y_new for I = 12), then k_I = f(t_I, ·).
    #[inline(always)]
    fn stage<const I: usize, const M: usize>(&mut self, h: f64, t_new: f64) {
        let out = if I == STAGES {
            &mut self.y_new
        } else {
            &mut self.stage
        };
        let (weights, ks) = nonzero_terms::<_, M>(&A[I][..I], &self.k[..I], h);
        pass_on::<M>(
            self.isa,
            out.as_mut_slice(),
            Some(self.y.as_slice()),
            &weights,
            &ks,
        );
        let t_stage = if I == STAGES {
            t_new
        } else {
            self.t + C[I] * h
        };
        self.derivative(I, t_stage);
    }

    /// k_s = f(t_s, ·) of the state the stage sum just wrote (y_new for s = 12). One call for
    /// all stages (the right-hand side is compiled once into the stepper, not twelve times).
    #[inline(never)]
    fn derivative(&mut self, s: usize, t_stage: f64) {
        let y = if s == STAGES {
            &self.y_new
        } else {
            &self.stage
        };
        self.system
            .rhs(&mut self.workspace, t_stage, y, &mut self.k[s]);
    }

    /// SciPy's DOP853 error norm (dop853.f): with e₅ = Σ E5_j k_j and e₃ = Σ E3_j k_j scaled
    /// componentwise by atol + rtol max(|y|, |y_new|), ‖err‖ = |h| ‖e₅‖² / √(n (‖e₅‖² +
    /// 0.01 ‖e₃‖²)).
    fn error_norm(&mut self, h: f64) -> f64 {
        let n = self.y.as_slice().len();
        if n == 0 {
            return 0.0;
        }
        // e₅ into the stage buffer, e₃ into the scratch vector (both free until the next step).
        let (e5, ks) = nonzero_terms::<_, { nonzero_count(&E5) }>(&E5, &self.k[..13], 1.0);
        pass_on::<{ nonzero_count(&E5) }>(self.isa, self.stage.as_mut_slice(), None, &e5, &ks);
        let (e3, ks) = nonzero_terms::<_, { nonzero_count(&E3) }>(&E3, &self.k[..13], 1.0);
        pass_on::<{ nonzero_count(&E3) }>(self.isa, self.scratch.as_mut_slice(), None, &e3, &ks);
        let (y, y_new) = (self.y.as_slice(), self.y_new.as_slice());
        let (rtol, atol) = (self.options.rtol, &self.options.atol);
        let e5 = scaled_sum_of_squares(1.0, &self.stage.as_slice()[..n], y, y_new, rtol, atol);
        let e3 = scaled_sum_of_squares(1.0, &self.scratch.as_slice()[..n], y, y_new, rtol, atol);
        if e5 == 0.0 && e3 == 0.0 {
            return 0.0;
        }
        h.abs() * e5 / ((e5 + 0.01 * e3) * n as f64).sqrt()
    }

    /// Reports the accepted step (t, y) → (t_new, y_new) and moves to t_new.
    fn accept(&mut self, t_new: f64, h: f64) {
        match &self.output {
            Output::Steps => {
                self.solution.t.push(t_new);
                self.solution.y.push(self.y_new.clone());
            }
            Output::Times(ts) => {
                let mut prepared = false;
                while self.next_output < ts.len() && ts[self.next_output] <= t_new {
                    let t_out = ts[self.next_output];
                    let value = if t_out == t_new {
                        self.y_new.clone()
                    } else {
                        if !prepared {
                            prepare_dense(
                                self.isa,
                                self.system,
                                &mut self.workspace,
                                self.t,
                                h,
                                &self.y,
                                &self.y_new,
                                &mut self.k,
                                &mut self.stage,
                                &mut self.dense,
                            );
                            self.solution.stats.n_rhs_evals += STAGES_EXTENDED - STAGES - 1;
                            prepared = true;
                        }
                        interpolate(&self.y, &self.dense, (t_out - self.t) / h)
                    };
                    self.solution.t.push(t_out);
                    self.solution.y.push(value);
                    self.next_output += 1;
                }
            }
        }
        self.t = t_new;
        std::mem::swap(&mut self.y, &mut self.y_new);
        // FSAL: k_12 is f(t_new, y_new).
        self.k.swap(0, STAGES);
    }

    /// One fixed step of size h without error control (for order-of-convergence tests).
    pub fn fixed_step(&mut self, h: f64) {
        let t_new = self.t + h;
        self.rk_stages(h, t_new);
        self.solution.stats.n_rhs_evals += STAGES;
        self.solution.stats.n_accepted += 1;
        self.t = t_new;
        std::mem::swap(&mut self.y, &mut self.y_new);
        self.k.swap(0, STAGES);
    }

    /// The dense output at θ ∈ [0, 1] of a fixed step of size h from the current state (for
    /// order tests): takes the step, evaluates the interpolant and steps back.
    #[cfg(test)]
    fn dense_of_step(&mut self, h: f64, theta: f64) -> S::State {
        let t_new = self.t + h;
        self.rk_stages(h, t_new);
        prepare_dense(
            self.isa,
            self.system,
            &mut self.workspace,
            self.t,
            h,
            &self.y,
            &self.y_new,
            &mut self.k,
            &mut self.stage,
            &mut self.dense,
        );
        interpolate(&self.y, &self.dense, theta)
    }
}

/// The three extra stages k_13..k_15 of the step (t, y) → (t + h, y_new) and the dense
/// output's vectors F_0..F_6 (SciPy's `DOP853._dense_output_impl`, dop853.f `cont`):
/// F_0 = Δy, F_1 = h k_0 − Δy, F_2 = 2Δy − h (k_0 + k_12), F_{3+r} = h Σ_j D_rj k_j.
#[allow(clippy::too_many_arguments)]
fn prepare_dense<S: OdeSystem>(
    isa: Isa,
    system: &S,
    workspace: &mut S::Workspace,
    t: f64,
    h: f64,
    y: &S::State,
    y_new: &S::State,
    k: &mut [S::State; STAGES_EXTENDED],
    stage: &mut S::State,
    dense: &mut [S::State; 7],
) {
    for s in STAGES + 1..STAGES_EXTENDED {
        let (done, rest) = k.split_at_mut(s);
        combine_on(
            isa,
            stage.as_mut_slice(),
            Some(y.as_slice()),
            A[s][..s]
                .iter()
                .zip(done.iter())
                .filter(|(a, _)| **a != 0.0)
                .map(|(a, k)| (h * a, k.as_slice())),
        );
        system.rhs(workspace, t + C[s] * h, stage, &mut rest[0]);
    }
    let (y, y_new) = (y.as_slice(), y_new.as_slice());
    let (f_old, f_new) = (k[0].as_slice(), k[STAGES].as_slice());
    let [f0, f1, f2, rest @ ..] = dense;
    for i in 0..y.len() {
        let dy = y_new[i] - y[i];
        f0.as_mut_slice()[i] = dy;
        f1.as_mut_slice()[i] = h * f_old[i] - dy;
        f2.as_mut_slice()[i] = 2.0 * dy - h * (f_new[i] + f_old[i]);
    }
    for (f, d) in rest.iter_mut().zip(D.iter()) {
        combine_on(
            isa,
            f.as_mut_slice(),
            None,
            d.iter()
                .zip(k.iter())
                .filter(|(w, _)| **w != 0.0)
                .map(|(w, k)| (h * w, k.as_slice())),
        );
    }
}

/// The 7th-order interpolant at θ: y + θ(F_0 + (1−θ)(F_1 + θ(F_2 + (1−θ)(F_3 + θ(F_4 +
/// (1−θ)(F_5 + θ F_6)))))), SciPy's `Dop853DenseOutput`.
fn interpolate<St: OdeState>(y: &St, dense: &[St; 7], theta: f64) -> St {
    let mut out = y.clone();
    let o = out.as_mut_slice();
    let f: [&[f64]; 7] = std::array::from_fn(|r| dense[r].as_slice());
    let u = 1.0 - theta;
    for (i, x) in o.iter_mut().enumerate() {
        let mut v = f[6][i] * theta;
        v = (v + f[5][i]) * u;
        v = (v + f[4][i]) * theta;
        v = (v + f[3][i]) * u;
        v = (v + f[2][i]) * theta;
        v = (v + f[1][i]) * u;
        v = (v + f[0][i]) * theta;
        *x += v;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ode::{integrate, Atol, Options, Output};
    use nalgebra::SVector;

    /// Σ_i w_i c_i^k over the first `w.len()` nodes.
    fn moment(w: &[f64], k: i32) -> f64 {
        w.iter().zip(C.iter()).map(|(w, c)| w * c.powi(k)).sum()
    }

    #[test]
    fn tableau_meets_its_order_conditions() {
        let b = &A[STAGES][..STAGES];
        // Row sums: c_i = Σ_j a_ij, for every stage and the dense output's three.
        for (i, row) in A.iter().enumerate() {
            let sum: f64 = row.iter().sum();
            assert!((sum - C[i]).abs() < 1e-13, "row {i}: {sum} vs {}", C[i]);
        }
        // Quadrature conditions up to order 8: Σ b_i c_i^k = 1/(k + 1), k = 0..7.
        for k in 0..8 {
            let m = moment(b, k);
            let exact = 1.0 / f64::from(k + 1);
            assert!((m - exact).abs() < 1e-13, "k = {k}: {m} vs {exact}");
        }
        // ... and not of order 9 (so the check above can fail).
        assert!((moment(b, 8) - 1.0 / 9.0).abs() > 1e-12 || (moment(b, 9) - 0.1).abs() > 1e-12);
        // Two tree conditions beyond quadrature: Σ b_i a_ij c_j^k = 1/((k + 1)(k + 2)), and
        // Σ b_i c_i a_ij c_j^5 = 1/(6 · 8) (order 8: 1/((k+1)(k+3)) with k = 5).
        for k in 0..7 {
            let s: f64 = (0..STAGES)
                .map(|i| b[i] * (0..i).map(|j| A[i][j] * C[j].powi(k)).sum::<f64>())
                .sum();
            let exact = 1.0 / f64::from((k + 1) * (k + 2));
            assert!((s - exact).abs() < 1e-12, "k = {k}: {s} vs {exact}");
        }
        let s: f64 = (0..STAGES)
            .map(|i| b[i] * C[i] * (0..i).map(|j| A[i][j] * C[j].powi(5)).sum::<f64>())
            .sum();
        assert!((s - 1.0 / 48.0).abs() < 1e-12, "{s}");
        // The embedded weights B − E5 (order 5) and B − E3 (order 3): E5 is orthogonal to
        // c^0..c^4, E3 to c^0..c^2, and neither to the next power.
        for k in 0..5 {
            assert!(
                moment(&E5, k).abs() < 1e-12,
                "E5, k = {k}: {}",
                moment(&E5, k)
            );
        }
        for k in 0..3 {
            assert!(
                moment(&E3, k).abs() < 1e-12,
                "E3, k = {k}: {}",
                moment(&E3, k)
            );
        }
        assert!(moment(&E3, 3).abs() > 1e-6, "{}", moment(&E3, 3));
        // The dense output's extra nodes (SciPy's C_EXTRA).
        assert_eq!(&C[13..], &[0.1, 0.2, 0.777777777777777777777777777778]);
    }

    /// y₁′ = −2t y₁² (y₁ = 1/(1 + t²)), y₂′ = y₂(1 − y₂) (y₂ = 1/(1 + e^(−t)) from 1/2):
    /// nonlinear and non-autonomous, so every tree of the order conditions counts.
    struct Nonlinear;
    impl OdeSystem for Nonlinear {
        type State = SVector<f64, 2>;
        type Workspace = ();
        fn workspace(&self) {}
        fn rhs(&self, _: &mut (), t: f64, y: &Self::State, dy: &mut Self::State) {
            dy[0] = -2.0 * t * y[0] * y[0];
            dy[1] = y[1] * (1.0 - y[1]);
        }
    }
    fn exact(t: f64) -> SVector<f64, 2> {
        SVector::from([1.0 / (1.0 + t * t), 1.0 / (1.0 + (-t).exp())])
    }

    fn slopes(hs: &[f64], errors: &[f64]) -> Vec<f64> {
        (1..hs.len())
            .map(|i| (errors[i - 1] / errors[i]).ln() / (hs[i - 1] / hs[i]).ln())
            .collect()
    }

    /// The Kepler problem on a circular orbit: x″ = −x/|x|³, x(t) = (cos t, sin t), nonlinear.
    struct Kepler;
    impl OdeSystem for Kepler {
        type State = SVector<f64, 4>;
        type Workspace = ();
        fn workspace(&self) {}
        fn rhs(&self, _: &mut (), _t: f64, y: &Self::State, dy: &mut Self::State) {
            let r3 = (y[0] * y[0] + y[1] * y[1]).powf(1.5);
            dy[0] = y[2];
            dy[1] = y[3];
            dy[2] = -y[0] / r3;
            dy[3] = -y[1] / r3;
        }
    }

    #[test]
    fn eighth_order_convergence() {
        // Global error at t = 20 with fixed steps h: slope log(err)/log(h) ≈ 8.
        let orbit = |t: f64| SVector::from([t.cos(), t.sin(), -t.sin(), t.cos()]);
        // (Smaller steps reach round-off: 1e-12 at h = 0.1.)
        let hs: [f64; 3] = [20.0 / 100.0, 20.0 / 125.0, 20.0 / 160.0];
        let errors: Vec<f64> = hs
            .iter()
            .map(|&h| {
                let mut s = Dop853::new(
                    &Kepler,
                    0.0,
                    orbit(0.0),
                    20.0,
                    Output::Steps,
                    Options::default(),
                )
                .unwrap();
                for _ in 0..(20.0 / h).round() as usize {
                    s.fixed_step(h);
                }
                (s.y() - orbit(20.0)).norm()
            })
            .collect();
        assert!(errors[2] > 5e-12, "{errors:?}");
        for slope in slopes(&hs, &errors) {
            assert!(
                (slope - 8.0).abs() < 0.4,
                "slope {slope}, errors {errors:?}"
            );
        }
    }

    #[test]
    fn dense_output_is_seventh_order() {
        // Local error of the interpolant inside one step from the exact state: O(h⁸).
        let (t0, theta) = (0.3, 0.37);
        let hs: [f64; 4] = [0.8, 0.4, 0.2, 0.1];
        let errors: Vec<f64> = hs
            .iter()
            .map(|&h| {
                let mut s = Dop853::new(
                    &Nonlinear,
                    t0,
                    exact(t0),
                    10.0,
                    Output::Steps,
                    Options::default(),
                )
                .unwrap();
                (s.dense_of_step(h, theta) - exact(t0 + theta * h)).norm()
            })
            .collect();
        for slope in slopes(&hs, &errors) {
            assert!(
                (slope - 8.0).abs() < 0.6,
                "slope {slope}, errors {errors:?}"
            );
        }
        // The interpolant's ends are the step's ends.
        let mut s = Dop853::new(
            &Nonlinear,
            t0,
            exact(t0),
            10.0,
            Output::Steps,
            Options::default(),
        )
        .unwrap();
        let start = s.dense_of_step(0.5, 0.0);
        assert_eq!(start, exact(t0));
        let end = s.dense_of_step(0.5, 1.0);
        assert!((end - s.y_new).norm() < 1e-15);
    }

    #[test]
    fn tolerances_are_met_and_dense_stages_only_where_needed() {
        let opts = Options {
            method: Method::Dop853,
            rtol: 1e-10,
            atol: Atol::Scalar(1e-12),
            ..Options::default()
        };
        let ts: Vec<f64> = (0..=100).map(|i| f64::from(i) * 0.1).collect();
        let sol = integrate(
            &Nonlinear,
            0.0,
            exact(0.0),
            10.0,
            Output::Times(ts.clone()),
            &opts,
        )
        .unwrap();
        assert!(sol.failure.is_none());
        assert_eq!(sol.t, ts);
        assert_eq!(sol.stats.method, Method::Dop853);
        let worst = sol
            .t
            .iter()
            .zip(&sol.y)
            .map(|(&t, y)| (y - exact(t)).norm())
            .fold(0.0, f64::max);
        assert!(worst < 1e-9, "{worst}");
        // 2 evaluations to start, 12 per attempt, 3 per step holding output times inside it.
        let attempts = sol.stats.n_accepted + sol.stats.n_rejected;
        let extra = sol.stats.n_rhs_evals - 2 - 12 * attempts;
        assert!(extra.is_multiple_of(3) && extra > 0 && extra / 3 <= sol.stats.n_accepted);
        // Every step: no dense output at all.
        let sol = integrate(&Nonlinear, 0.0, exact(0.0), 10.0, Output::Steps, &opts).unwrap();
        let attempts = sol.stats.n_accepted + sol.stats.n_rejected;
        assert_eq!(sol.stats.n_rhs_evals, 2 + 12 * attempts);
        assert!((sol.y.last().unwrap() - exact(10.0)).norm() < 1e-9);
    }

    #[test]
    fn fewer_steps_than_rk45_at_tight_tolerance() {
        let opts = |method| Options {
            method,
            rtol: 1e-11,
            atol: Atol::Scalar(1e-13),
            ..Options::default()
        };
        let run =
            |m| integrate(&Nonlinear, 0.0, exact(0.0), 10.0, Output::Steps, &opts(m)).unwrap();
        let (a, b) = (run(Method::Rk45), run(Method::Dop853));
        assert_eq!(a.stats.method, Method::Rk45);
        assert!(
            b.stats.n_rhs_evals * 2 < a.stats.n_rhs_evals,
            "{:?} {:?}",
            a.stats,
            b.stats
        );
    }

    #[test]
    fn max_steps_and_blow_up_fail_as_for_rk45() {
        let opts = Options {
            method: Method::Dop853,
            rtol: 1e-12,
            atol: Atol::Scalar(1e-14),
            max_steps: 5,
            ..Options::default()
        };
        let sol = integrate(&Nonlinear, 0.0, exact(0.0), 100.0, Output::Steps, &opts).unwrap();
        let failure = sol.failure.unwrap();
        assert!(matches!(
            failure.kind,
            FailureKind::MaxStepsExceeded { max_steps: 5 }
        ));
        assert_eq!(sol.t.len(), sol.stats.n_accepted + 1);
        assert!(failure.t > 0.0 && failure.t < 100.0);

        // y′ = y², y(0) = 1: blows up at t = 1.
        struct BlowUp;
        impl OdeSystem for BlowUp {
            type State = SVector<f64, 1>;
            type Workspace = ();
            fn workspace(&self) {}
            fn rhs(&self, _: &mut (), _t: f64, y: &Self::State, dy: &mut Self::State) {
                dy[0] = y[0] * y[0];
            }
        }
        let opts = Options {
            method: Method::Dop853,
            ..Options::default()
        };
        let sol = integrate(
            &BlowUp,
            0.0,
            SVector::from([1.0]),
            2.0,
            Output::Steps,
            &opts,
        )
        .unwrap();
        let f = sol.failure.unwrap();
        assert!(f.t < 1.0 + 1e-6 && f.t > 0.99, "{f:?}");
    }

    #[test]
    fn output_limit_and_stops() {
        let opts = Options {
            method: Method::Dop853,
            rtol: 1e-12,
            atol: Atol::Scalar(1e-14),
            max_output_values: 2 * 10,
            ..Options::default()
        };
        let sol = integrate(&Nonlinear, 0.0, exact(0.0), 100.0, Output::Steps, &opts).unwrap();
        assert!(matches!(
            sol.failure.unwrap().kind,
            FailureKind::OutputLimit { max_values: 20 }
        ));
        assert_eq!(sol.t.len(), 10);
        let opts = Options {
            method: Method::Dop853,
            ..Options::default()
        };
        let mut s = Dop853::new(&Nonlinear, 0.0, exact(0.0), 5.0, Output::Steps, opts)
            .unwrap()
            .with_stops(vec![1.234, 3.21, 7.0]);
        assert_eq!(s.advance(usize::MAX), Progress::Finished);
        let sol = s.into_solution();
        assert!(sol.t.contains(&1.234) && sol.t.contains(&3.21));
        assert_eq!(*sol.t.last().unwrap(), 5.0);
    }
}
