//! gearphase scenarios on an FMU: the FMU's variables as the scenario's [`Vocabulary`], and a
//! [`Target`] that runs a case on a fresh instance. A case's `set` entries become start values
//! of the FMU's parameters (in the instantiated state, before initialisation); its inputs are
//! set at each sample instant where they change, after initialisation, and every sample is
//! read after the step that reaches it.

use gearphase::scenario::{self, Case, CaseRun, Target, TargetError, Vocabulary};
use gearphase::schema::Value;

use std::sync::Mutex;
use std::time::{Duration, Instant};

use crate::{Error, Fmu, Instance, Kind, Unpacked, Variable};

/// The variables of `fmu` a scenario may use: inputs (Real, Integer and Boolean inputs), the
/// signals (outputs, locals and calculated parameters) and the parameters.
pub fn vocabulary(fmu: &Unpacked) -> Vocabulary {
    let md = fmu.model_description();
    let numeric = |v: &&Variable| {
        matches!(
            v.kind,
            Kind::Real | Kind::Integer | Kind::Boolean | Kind::Enumeration(_)
        )
    };
    let names = |f: &dyn Fn(&Variable) -> bool| {
        md.variables
            .iter()
            .filter(numeric)
            .filter(|v| f(v))
            .map(|v| v.name.clone())
            .collect::<Vec<_>>()
    };
    Vocabulary {
        name: format!("{} ({})", fmu.path(), md.model_identifier),
        inputs: names(&|v| v.causality == "input" && !matches!(v.kind, Kind::Enumeration(_))),
        outputs: names(&|v| {
            matches!(
                v.causality.as_str(),
                "output" | "local" | "calculatedParameter"
            )
        }),
        parameters: Some(
            md.variables
                .iter()
                .filter(|v| v.causality == "parameter" && v.variability != "constant")
                .map(|v| v.name.clone())
                .collect(),
        ),
    }
}

/// Checks every case's settings against the types (and declared bounds) of the FMU's
/// variables, before anything runs; the error names the file, the line and the setting.
pub fn check_settings(
    fmu: &Unpacked,
    sc: &scenario::Scenario,
) -> Result<(), scenario::ScenarioError> {
    let md = fmu.model_description();
    for c in &sc.cases {
        for s in &c.sets {
            let err = |reason: String| scenario::ScenarioError {
                origin: sc.origin.clone(),
                line: s.line,
                field: s.field.clone(),
                reason,
            };
            let v = md
                .variable(&s.path)
                .ok_or_else(|| err(format!("{} has no such variable", fmu.path())))?;
            setting_for(v, &s.value).map_err(err)?;
        }
    }
    Ok(())
}

/// A bound variable.
#[derive(Debug, Clone)]
struct Bound {
    vr: u32,
    kind: Kind,
}

/// One case on one instance of an FMU.
pub struct FmuTarget {
    inst: Instance,
    time: f64,
    inputs: Vec<Bound>,
    signals: Vec<Bound>,
    /// The Real signals' positions and value references (read in one fmi2GetReal), and room
    /// for their values.
    real_at: Vec<usize>,
    real_vr: Vec<u32>,
    real_buf: Vec<f64>,
    /// The same for Integer and Enumeration signals (one fmi2GetInteger).
    int_at: Vec<usize>,
    int_vr: Vec<u32>,
    int_buf: Vec<i32>,
    teeth: f64,
    has_speed: bool,
}

/// The value of setting `value` for variable `v`, or why it does not fit.
fn setting_for(v: &Variable, value: &Value) -> Result<SetValue, String> {
    let int = |x: i64| i32::try_from(x).map_err(|_| format!("{x} is not a 32-bit Integer"));
    match (&v.kind, value) {
        (Kind::Real, Value::Real(x)) => Ok(SetValue::Real(*x)),
        (Kind::Real, Value::Integer(i)) => Ok(SetValue::Real(*i as f64)),
        (Kind::Integer, Value::Integer(i)) => Ok(SetValue::Integer(int(*i)?)),
        (Kind::Boolean, Value::Integer(i)) if *i == 0 || *i == 1 => Ok(SetValue::Boolean(*i == 1)),
        (Kind::Boolean, Value::Choice(s)) if s == "true" || s == "false" => {
            Ok(SetValue::Boolean(s == "true"))
        }
        (Kind::String, Value::Choice(s)) => Ok(SetValue::String(s.clone())),
        (Kind::Enumeration(items), Value::Choice(s)) => items
            .iter()
            .find(|(n, _)| n == s)
            .map(|(_, x)| int(*x).map(SetValue::Integer))
            .unwrap_or_else(|| {
                Err(format!(
                    "{s:?} is not an item of its enumeration ({})",
                    items
                        .iter()
                        .map(|x| x.0.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ))
            }),
        (Kind::Enumeration(_), Value::Integer(i)) => Ok(SetValue::Integer(int(*i)?)),
        (k, v) => {
            let want = match k {
                Kind::Real => "a number (Real)",
                Kind::Integer => "a whole number (Integer)",
                Kind::Boolean => "true, false, 0 or 1 (Boolean)",
                Kind::String => "a string (String)",
                Kind::Enumeration(_) => "an item's name or value (Enumeration)",
            };
            let got = match v {
                Value::Real(x) => format!("{x}"),
                Value::Integer(i) => format!("{i}"),
                Value::Choice(s) => format!("the string {s:?}"),
                Value::Unset => "no value".to_string(),
            };
            Err(format!("expects {want}, not {got}"))
        }
    }
}

enum SetValue {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
}

impl FmuTarget {
    /// A fresh instance of `fmu` for `case`: instantiated, its experiment set up from 0 to the
    /// case's duration, the case's settings applied, initialised. The error names the call
    /// the FMU refused, or the setting that does not fit its variable.
    pub fn new(fmu: &Fmu, case: &Case) -> Result<FmuTarget, Error> {
        let md = fmu.model_description();
        let mut inst = fmu.instantiate(&case.name, false)?;
        inst.setup_experiment(0.0, Some(case.duration_s))?;
        for s in &case.sets {
            let v = md
                .variable(&s.path)
                .ok_or_else(|| Error::Usage(format!("set.{}: no such variable", s.path)))?;
            let value = setting_for(v, &s.value)
                .map_err(|e| Error::Usage(format!("set.{} (line {}): {e}", s.path, s.line)))?;
            let vr = [v.vr];
            match value {
                SetValue::Real(x) => inst.set_real(&vr, &[x])?,
                SetValue::Integer(x) => inst.set_integer(&vr, &[x])?,
                SetValue::Boolean(x) => inst.set_boolean(&vr, &[x])?,
                SetValue::String(x) => inst.set_string(&vr, &[x.as_str()])?,
            }
        }
        inst.initialize()?;
        let teeth = match md.variable("gear.teeth_pinion") {
            Some(v) if v.kind == Kind::Integer => {
                let mut x = [0];
                inst.get_integer(&[v.vr], &mut x)?;
                f64::from(x[0])
            }
            _ => f64::NAN,
        };
        let has_speed = md
            .variable("input_speed")
            .is_some_and(|v| v.kind == Kind::Real);
        Ok(FmuTarget {
            inst,
            time: 0.0,
            inputs: Vec::new(),
            signals: Vec::new(),
            real_at: Vec::new(),
            real_vr: Vec::new(),
            real_buf: Vec::new(),
            int_at: Vec::new(),
            int_vr: Vec::new(),
            int_buf: Vec::new(),
            teeth,
            has_speed,
        })
    }
}

impl FmuTarget {
    fn bind_all(md: &crate::ModelDescription, names: &[String]) -> Result<Vec<Bound>, TargetError> {
        names
            .iter()
            .map(|n| {
                md.variable(n)
                    .map(|v| Bound {
                        vr: v.vr,
                        kind: v.kind.clone(),
                    })
                    .ok_or_else(|| TargetError::external(format!("the FMU has no variable {n}")))
            })
            .collect()
    }
}

/// Targets built for one FMU (the model description is needed at bind time).
pub struct Bindable<'a> {
    fmu: &'a Fmu,
    target: FmuTarget,
}

impl Target for Bindable<'_> {
    fn bind(&mut self, inputs: &[String], signals: &[String]) -> Result<(), TargetError> {
        let md = self.fmu.model_description();
        let tg = &mut self.target;
        tg.inputs = FmuTarget::bind_all(md, inputs)?;
        tg.signals = FmuTarget::bind_all(md, signals)?;
        (tg.real_at, tg.real_vr) = tg
            .signals
            .iter()
            .enumerate()
            .filter(|(_, b)| b.kind == Kind::Real)
            .map(|(i, b)| (i, b.vr))
            .unzip();
        tg.real_buf = vec![0.0; tg.real_vr.len()];
        (tg.int_at, tg.int_vr) = tg
            .signals
            .iter()
            .enumerate()
            .filter(|(_, b)| matches!(b.kind, Kind::Integer | Kind::Enumeration(_)))
            .map(|(i, b)| (i, b.vr))
            .unzip();
        tg.int_buf = vec![0; tg.int_vr.len()];
        Ok(())
    }

    fn set_inputs(&mut self, t: f64, values: &[f64]) -> Result<(), TargetError> {
        let tg = &mut self.target;
        for (b, &x) in tg.inputs.iter().zip(values) {
            let r = match b.kind {
                Kind::Real => tg.inst.set_real(&[b.vr], &[x]),
                Kind::Integer if x.fract() == 0.0 && x.abs() <= f64::from(i32::MAX) => {
                    tg.inst.set_integer(&[b.vr], &[x as i32])
                }
                Kind::Boolean if x == 0.0 || x == 1.0 => tg.inst.set_boolean(&[b.vr], &[x == 1.0]),
                _ => Err(Error::Usage(format!(
                    "{x} does not fit the input's type {:?}",
                    b.kind
                ))),
            };
            r.map_err(|e| TargetError::external(e).at(t))?;
        }
        Ok(())
    }

    fn read(&mut self, out: &mut [f64]) -> Result<(), TargetError> {
        let tg = &mut self.target;
        // The Real signals in one call.
        if !tg.real_vr.is_empty() {
            tg.inst
                .get_real(&tg.real_vr, &mut tg.real_buf)
                .map_err(TargetError::external)?;
            for (&i, &x) in tg.real_at.iter().zip(&tg.real_buf) {
                out[i] = x;
            }
        }
        if !tg.int_vr.is_empty() {
            tg.inst
                .get_integer(&tg.int_vr, &mut tg.int_buf)
                .map_err(TargetError::external)?;
            for (&i, &x) in tg.int_at.iter().zip(&tg.int_buf) {
                out[i] = f64::from(x);
            }
        }
        for (i, b) in tg.signals.iter().enumerate() {
            if b.kind == Kind::Boolean {
                let mut x = [false];
                tg.inst
                    .get_boolean(&[b.vr], &mut x)
                    .map_err(TargetError::external)?;
                out[i] = f64::from(u8::from(x[0]));
            }
        }
        Ok(())
    }

    fn advance(&mut self, _t: f64, dt: f64) -> Result<(), TargetError> {
        let tg = &mut self.target;
        // The communication point is the FMU's own time (the sum of the steps taken), as an
        // FMU that checks it against its time expects.
        tg.inst
            .do_step(tg.time, dt)
            .map_err(TargetError::external)?;
        tg.time += dt;
        Ok(())
    }

    fn has(&self, name: &str) -> bool {
        name == "input_speed" && self.target.has_speed
    }

    fn teeth(&self) -> f64 {
        self.target.teeth
    }
}

/// The FMI call in progress and when it began, for a watchdog thread that ends a process
/// whose FMU does not return (see [`run_watched`]).
#[derive(Debug, Default)]
pub struct Watch {
    now: Mutex<Option<(&'static str, f64, Instant)>>,
}

impl Watch {
    fn begin(&self, call: &'static str, t: f64) {
        if let Ok(mut g) = self.now.lock() {
            *g = Some((call, t, Instant::now()));
        }
    }

    fn end(&self) {
        if let Ok(mut g) = self.now.lock() {
            *g = None;
        }
    }

    /// The call in progress for longer than `limit`, if one is: its name, the simulated time
    /// it was made at and how long it has run.
    pub fn overdue(&self, limit: Duration) -> Option<(&'static str, f64, Duration)> {
        let g = self.now.lock().ok()?;
        let (call, t, since) = (*g)?;
        let d = since.elapsed();
        (d > limit).then_some((call, t, d))
    }
}

/// A target whose every call is timed by a [`Watch`].
struct Watched<'a, T: Target> {
    inner: T,
    watch: &'a Watch,
}

impl<T: Target> Target for Watched<'_, T> {
    fn bind(&mut self, inputs: &[String], signals: &[String]) -> Result<(), TargetError> {
        self.inner.bind(inputs, signals)
    }

    fn set_inputs(&mut self, t: f64, values: &[f64]) -> Result<(), TargetError> {
        self.watch.begin("fmi2Set* (the inputs)", t);
        let r = self.inner.set_inputs(t, values);
        self.watch.end();
        r
    }

    fn read(&mut self, out: &mut [f64]) -> Result<(), TargetError> {
        self.watch.begin("fmi2Get* (the signals)", f64::NAN);
        let r = self.inner.read(out);
        self.watch.end();
        r
    }

    fn advance(&mut self, t: f64, dt: f64) -> Result<(), TargetError> {
        self.watch.begin("fmi2DoStep", t);
        let r = self.inner.advance(t, dt);
        self.watch.end();
        r
    }

    fn has(&self, name: &str) -> bool {
        self.inner.has(name)
    }

    fn teeth(&self) -> f64 {
        self.inner.teeth()
    }
}

/// Runs `case` on a fresh instance of `fmu` and judges it; an instance the FMU refuses to
/// make or initialise is the case's error (the run of the other cases goes on).
pub fn run(fmu: &Fmu, case: &Case) -> CaseRun {
    run_watched(fmu, case, &Watch::default(), &mut |_| {})
}

/// [`run`] with every FMI call (instantiation and initialisation, each input, read and step,
/// termination and freeing) marked in `watch`, so that another thread can see a call that
/// does not return; `judged` sees the run once it is judged, before the instance is
/// terminated and freed (which may fail in ways of their own).
pub fn run_watched(
    fmu: &Fmu,
    case: &Case,
    watch: &Watch,
    judged: &mut dyn FnMut(&CaseRun),
) -> CaseRun {
    watch.begin("fmi2Instantiate to fmi2ExitInitializationMode", 0.0);
    let made = FmuTarget::new(fmu, case);
    watch.end();
    match made {
        Ok(target) => {
            let mut b = Watched {
                inner: Bindable { fmu, target },
                watch,
            };
            let run = scenario::run_on(case, &mut b);
            judged(&run);
            watch.begin("fmi2Terminate and fmi2FreeInstance", case.duration_s);
            drop(b);
            watch.end();
            run
        }
        Err(e) => {
            let run = scenario::run::failed(case, e.to_string());
            judged(&run);
            run
        }
    }
}
