//! FMU cases out of process. An FMU's code is not ours: it may crash (SIGSEGV, abort, a stack
//! overflow), call `exit`, loop or sleep in any call. `scenario run --target fmu:` therefore
//! runs every case in a worker process of its own (this program again, with the hidden
//! subcommand `scenario worker`), on the FMU the parent unpacked once; only the parent writes
//! reports. What the worker does not report is the case's error:
//! - a crash, a signal or an exit before the case is judged (its status and the worker's last
//!   output are named);
//! - an FMI call that does not return within the per-call limit (the worker's watchdog writes
//!   the error and ends the worker at once);
//! - a case that does not end within the per-case limit (the parent kills the worker).
//!
//! The worker writes its [`CaseRun`] to `result.partial`, ends the instance (fmi2Terminate and
//! fmi2FreeInstance, which may crash too) and only then renames it to `result`: a result file
//! is a case that ran and was freed. The encoding is private to this program (the parent and
//! the worker are one executable): magic, then length-prefixed strings and raw `f64` bits.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{anyhow, Context};
use gearphase::scenario::{CaseRun, Verdict};

use crate::scenario::Limits;

/// Most bytes of a worker's own output quoted in a case's error.
const LOG_TAIL_BYTES: u64 = 600;

/// The worker's exit status after its watchdog ended an FMI call.
const EXIT_TIMED_OUT: i32 = 124;

const MAGIC: &[u8; 8] = b"GPCASE1\n";
const END: &[u8; 4] = b"END\n";

fn put_str(w: &mut impl Write, s: &str) -> std::io::Result<()> {
    w.write_all(&(s.len() as u64).to_le_bytes())?;
    w.write_all(s.as_bytes())
}

fn put_f64(w: &mut impl Write, x: f64) -> std::io::Result<()> {
    w.write_all(&x.to_bits().to_le_bytes())
}

fn put_opt(w: &mut impl Write, s: &Option<String>) -> std::io::Result<()> {
    match s {
        None => w.write_all(&[0]),
        Some(s) => {
            w.write_all(&[1])?;
            put_str(w, s)
        }
    }
}

/// Writes `run` in the worker's encoding.
fn encode(w: &mut impl Write, run: &CaseRun) -> std::io::Result<()> {
    w.write_all(MAGIC)?;
    w.write_all(&(run.columns.len() as u64).to_le_bytes())?;
    for c in &run.columns {
        put_str(w, c)?;
    }
    w.write_all(&(run.rows.len() as u64).to_le_bytes())?;
    for row in &run.rows {
        for &x in row {
            put_f64(w, x)?;
        }
    }
    w.write_all(&(run.verdicts.len() as u64).to_le_bytes())?;
    for v in &run.verdicts {
        put_str(w, &v.what)?;
        put_f64(w, v.measured)?;
        put_str(w, &v.expected)?;
        w.write_all(&[u8::from(v.pass)])?;
        w.write_all(&(v.line as u64).to_le_bytes())?;
        put_opt(w, &v.note)?;
    }
    put_opt(w, &run.error)?;
    w.write_all(END)
}

/// A reader of the encoding that refuses anything short, long or malformed.
struct Dec<'a> {
    b: &'a [u8],
}

impl Dec<'_> {
    fn take(&mut self, n: usize) -> anyhow::Result<&[u8]> {
        if self.b.len() < n {
            return Err(anyhow!("truncated"));
        }
        let (a, rest) = self.b.split_at(n);
        self.b = rest;
        Ok(a)
    }

    fn u64(&mut self) -> anyhow::Result<u64> {
        let a = self.take(8)?;
        Ok(u64::from_le_bytes(a.try_into()?))
    }

    /// A count of items of at least `size` bytes each, no more than the bytes left hold.
    fn count(&mut self, size: usize) -> anyhow::Result<usize> {
        let n = self.u64()?;
        if n > (self.b.len() / size.max(1)) as u64 {
            return Err(anyhow!("a count of {n} beyond the data"));
        }
        Ok(n as usize)
    }

    fn f64(&mut self) -> anyhow::Result<f64> {
        Ok(f64::from_bits(self.u64()?))
    }

    fn str(&mut self) -> anyhow::Result<String> {
        let n = self.count(1)?;
        Ok(String::from_utf8(self.take(n)?.to_vec())?)
    }

    fn opt(&mut self) -> anyhow::Result<Option<String>> {
        match self.take(1)?[0] {
            0 => Ok(None),
            1 => Ok(Some(self.str()?)),
            x => Err(anyhow!("flag {x}")),
        }
    }
}

fn decode(b: &[u8]) -> anyhow::Result<CaseRun> {
    let mut d = Dec { b };
    if d.take(MAGIC.len())? != MAGIC {
        return Err(anyhow!("not a case result"));
    }
    let nc = d.count(8)?;
    let columns = (0..nc)
        .map(|_| d.str())
        .collect::<anyhow::Result<Vec<_>>>()?;
    let nr = d.count(8 * nc.max(1))?;
    let mut rows = Vec::with_capacity(nr);
    for _ in 0..nr {
        rows.push(
            (0..nc)
                .map(|_| d.f64())
                .collect::<anyhow::Result<Vec<_>>>()?,
        );
    }
    let nv = d.count(8)?;
    let mut verdicts = Vec::with_capacity(nv);
    for _ in 0..nv {
        let what = d.str()?;
        let measured = d.f64()?;
        let expected = d.str()?;
        let pass = d.take(1)?[0] == 1;
        let line = d.u64()? as usize;
        let note = d.opt()?;
        verdicts.push(Verdict {
            what,
            measured,
            expected,
            pass,
            line,
            note,
        });
    }
    let error = d.opt()?;
    if d.take(END.len())? != END || !d.b.is_empty() {
        return Err(anyhow!("no end marker"));
    }
    Ok(CaseRun {
        columns,
        rows,
        verdicts,
        error,
    })
}

/// Writes `run` to `path`.partial and returns that path (renamed by [`commit`]).
fn write_partial(path: &Path, run: &CaseRun) -> std::io::Result<PathBuf> {
    let partial = path.with_extension("partial");
    let mut w = std::io::BufWriter::new(std::fs::File::create(&partial)?);
    encode(&mut w, run)?;
    w.into_inner().map_err(|e| e.into_error())?.sync_all()?;
    Ok(partial)
}

/// The worker's side: runs case `index` (named `name`) of `file` on the FMU unpacked in
/// `fmu_dir`, with a watchdog on every FMI call, and writes the result to `result`.
pub fn worker(
    file: &Path,
    fmu_dir: &Path,
    fmu_name: &str,
    index: usize,
    name: &str,
    call_s: f64,
    result: &Path,
) -> anyhow::Result<()> {
    die_with_parent();
    let fail = |msg: String| -> anyhow::Result<()> {
        let run = CaseRun {
            columns: vec!["time".into()],
            rows: Vec::new(),
            verdicts: Vec::new(),
            error: Some(msg),
        };
        let p = write_partial(result, &run)?;
        std::fs::rename(p, result)?;
        Ok(())
    };
    let unpacked = gearphase_master::Unpacked::at(fmu_dir, fmu_name)?;
    let vocab = gearphase_master::scenario::vocabulary(&unpacked);
    let sc = crate::scenario::load_for(file, Some(&vocab))?;
    let Some(case) = sc.cases.get(index).filter(|c| c.name == name) else {
        return fail(format!(
            "{}: case {} is no longer {name:?} (the file changed during the run)",
            file.display(),
            index + 1
        ));
    };
    let failed = |msg: String| -> std::io::Result<()> {
        let p = write_partial(result, &gearphase::scenario::run::failed(case, msg))?;
        std::fs::rename(p, result)
    };
    let fmu = match gearphase_master::Fmu::load(unpacked) {
        Ok(f) => f,
        Err(e) => return Ok(failed(e.to_string())?),
    };
    let watch = gearphase_master::scenario::Watch::default();
    let done = std::sync::atomic::AtomicBool::new(false);
    let limit = Duration::from_secs_f64(call_s);
    let mut partial: Option<std::io::Result<PathBuf>> = None;
    // The watchdog stops when the run ends, however it ends (a panic too).
    struct Done<'a>(&'a std::sync::atomic::AtomicBool);
    impl Drop for Done<'_> {
        fn drop(&mut self) {
            self.0.store(true, std::sync::atomic::Ordering::Release);
        }
    }
    std::thread::scope(|s| {
        s.spawn(|| {
            while !done.load(std::sync::atomic::Ordering::Acquire) {
                std::thread::sleep(Duration::from_millis(20));
                if let Some((call, t, d)) = watch.overdue(limit) {
                    let at = if t.is_finite() {
                        format!(" at t = {} s", gearphase::schema::fmt_number(t))
                    } else {
                        String::new()
                    };
                    // Its own file: the main thread may be writing the partial result.
                    let _ = std::fs::write(
                        result.with_extension("timeout"),
                        format!(
                            "{call}{at} did not return within {:.1} s (the per-call limit, \
                             --call-timeout); the FMU's process was ended",
                            d.as_secs_f64()
                        ),
                    );
                    // The FMU holds this process: end it without running its exit handlers.
                    // SAFETY: _exit takes no pointers and never returns.
                    unsafe { libc::_exit(EXIT_TIMED_OUT) };
                }
            }
        });
        // The result is written once judged, before the instance is terminated and freed,
        // and renamed into place only when that has returned.
        let _done = Done(&done);
        gearphase_master::scenario::run_watched(&fmu, case, &watch, &mut |run| {
            partial = Some(write_partial(result, run));
        });
    });
    match partial {
        Some(Ok(p)) => std::fs::rename(p, result)?,
        Some(Err(e)) => return Err(e).context("writing the case's result"),
        None => return Err(anyhow!("the case was not judged")),
    }
    Ok(())
}

/// Asks the kernel to kill this worker when its parent dies (a killed runner leaves no
/// worker running on without its limits), and ends it at once if the parent is gone already.
fn die_with_parent() {
    #[cfg(target_os = "linux")]
    {
        // SAFETY: prctl(PR_SET_PDEATHSIG) takes integer arguments only.
        unsafe { libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL, 0, 0, 0) };
        // SAFETY: getppid has no preconditions.
        if unsafe { libc::getppid() } == 1 {
            std::process::exit(1);
        }
    }
}

/// Loads the FMU's binary in a worker process and returns at once: a binary that cannot be
/// loaded, or whose initialisers crash or exit, is found before any case runs.
pub fn probe(fmu_dir: &Path, fmu_name: &str, result: &Path) -> anyhow::Result<()> {
    die_with_parent();
    let unpacked = gearphase_master::Unpacked::at(fmu_dir, fmu_name)?;
    let msg = match gearphase_master::Fmu::load(unpacked) {
        Ok(_) => String::new(),
        Err(e) => e.to_string(),
    };
    std::fs::write(result, msg)?;
    Ok(())
}

/// Whether the FMU unpacked in `fmu` loads: its binary and every function this master calls,
/// loaded in a worker process (so that its initialisers cannot harm this one). The error says
/// why not.
pub fn check_loads(fmu: &gearphase_master::Unpacked) -> Result<(), String> {
    let run = || -> anyhow::Result<Result<(), String>> {
        let w = Worker::new(fmu)?;
        let mut cmd = w.command();
        cmd.arg("--probe");
        let result = &w.result;
        let status = wait_within(cmd, &w.log, Duration::from_secs(60))?;
        Ok(match std::fs::read_to_string(result) {
            Ok(m) if m.is_empty() => Ok(()),
            Ok(m) => Err(m),
            Err(_) => Err(match status {
                Some(s) => format!(
                    "loading its binary, the process {}{}",
                    how_ended(&s),
                    w.log.tail()
                ),
                None => "loading its binary took more than 60 s".into(),
            }),
        })
    };
    run().unwrap_or_else(|e| Err(format!("{e:#}")))
}

/// A worker's temporary directory (removed when dropped), its result file, what it prints,
/// and the FMU it runs on.
struct Worker<'a> {
    _tmp: tempfile::TempDir,
    result: PathBuf,
    log: Log,
    fmu: &'a gearphase_master::Unpacked,
}

/// What a worker prints (the FMU's own output too), read from its pipes as it comes: only the
/// last [`LOG_TAIL_BYTES`] are kept, so an FMU printing without end fills no disk and no
/// memory.
#[derive(Clone, Default)]
struct Log(std::sync::Arc<std::sync::Mutex<LogTail>>);

#[derive(Default)]
struct LogTail {
    bytes: Vec<u8>,
    total: u64,
    open_pipes: u32,
}

impl Log {
    /// Reads `r` to its end on a thread of its own, keeping the tail.
    fn drain(&self, mut r: impl Read + Send + 'static) {
        if let Ok(mut g) = self.0.lock() {
            g.open_pipes += 1;
        }
        let me = self.clone();
        std::thread::spawn(move || {
            let mut buf = [0u8; 8192];
            loop {
                let n = loop {
                    match r.read(&mut buf) {
                        Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                        res => break res.unwrap_or(0),
                    }
                };
                let Ok(mut g) = me.0.lock() else { return };
                if n == 0 {
                    g.open_pipes -= 1;
                    return;
                }
                g.total += n as u64;
                g.bytes.extend_from_slice(&buf[..n]);
                let (len, keep) = (g.bytes.len(), LOG_TAIL_BYTES as usize);
                if len > 2 * keep {
                    g.bytes.drain(..len - keep);
                }
            }
        });
    }

    /// The end of what was printed, clipped and with control characters escaped, for a
    /// case's error (after waiting briefly for the pipes to close).
    fn tail(&self) -> String {
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_millis(200)
            && self.0.lock().map(|g| g.open_pipes > 0).unwrap_or(false)
        {
            std::thread::sleep(Duration::from_millis(5));
        }
        let Ok(g) = self.0.lock() else {
            return String::new();
        };
        let keep = LOG_TAIL_BYTES as usize;
        let b = &g.bytes[g.bytes.len().saturating_sub(keep)..];
        tail_text(b, g.total > LOG_TAIL_BYTES)
    }
}

impl<'a> Worker<'a> {
    fn new(fmu: &'a gearphase_master::Unpacked) -> anyhow::Result<Worker<'a>> {
        let tmp = tempfile::Builder::new()
            .prefix("gearphase-case-")
            .tempdir()
            .context("temporary directory of a worker")?;
        let result = tmp.path().join("result");
        Ok(Worker {
            _tmp: tmp,
            result,
            log: Log::default(),
            fmu,
        })
    }

    /// `gearphase scenario worker` with the FMU and the result file (values as `--flag=value`:
    /// a path may start with `-`).
    fn command(&self) -> Command {
        let exe = std::env::current_exe().unwrap_or_else(|_| PathBuf::from("gearphase"));
        let mut cmd = Command::new(exe);
        cmd.arg("scenario")
            .arg("worker")
            .arg(format!("--fmu-dir={}", self.fmu.dir().display()))
            .arg(format!("--fmu-name={}", self.fmu.path()))
            .arg(format!("--result={}", self.result.display()));
        cmd
    }
}

/// Starts `cmd` (its own process group, its output read into `log`) and waits at most
/// `limit`; `None` when it was killed (with its group) for taking longer.
fn wait_within(
    mut cmd: Command,
    log: &Log,
    limit: Duration,
) -> anyhow::Result<Option<std::process::ExitStatus>> {
    use std::os::unix::process::CommandExt;
    let mut child = cmd
        .process_group(0)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .context("starting a worker process")?;
    if let Some(o) = child.stdout.take() {
        log.drain(o);
    }
    if let Some(e) = child.stderr.take() {
        log.drain(e);
    }
    let t0 = Instant::now();
    let mut nap = Duration::from_millis(1);
    loop {
        if let Some(s) = child.try_wait().context("waiting for the worker")? {
            return Ok(Some(s));
        }
        if t0.elapsed() > limit {
            // The whole group: whatever the FMU started goes too.
            // SAFETY: kill takes integers only; the group is the child's own.
            unsafe { libc::kill(-(child.id() as i32), libc::SIGKILL) };
            let _ = child.kill();
            let _ = child.wait();
            return Ok(None);
        }
        std::thread::sleep(nap);
        nap = (nap * 2).min(Duration::from_millis(50));
    }
}

fn how_ended(status: &std::process::ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (status.signal(), status.code()) {
        (Some(sig), _) => format!("was killed by {}", signal_name(sig)),
        (None, Some(c)) => format!("exited with status {c}"),
        (None, None) => "ended".to_string(),
    }
}

/// The name of a signal number.
fn signal_name(sig: i32) -> String {
    let n = match sig {
        libc::SIGABRT => "SIGABRT",
        libc::SIGSEGV => "SIGSEGV",
        libc::SIGBUS => "SIGBUS",
        libc::SIGFPE => "SIGFPE",
        libc::SIGILL => "SIGILL",
        libc::SIGKILL => "SIGKILL",
        libc::SIGTERM => "SIGTERM",
        libc::SIGPIPE => "SIGPIPE",
        libc::SIGTRAP => "SIGTRAP",
        _ => return format!("signal {sig}"),
    };
    format!("{n} (signal {sig})")
}

/// The end of what a worker printed (`clipped`: more came before it), with control
/// characters escaped, for a case's error.
fn tail_text(b: &[u8], clipped: bool) -> String {
    let s: String = String::from_utf8_lossy(b)
        .trim()
        .chars()
        .flat_map(|c| {
            if c == '\n' {
                " | ".chars().collect::<Vec<_>>()
            } else if c.is_control() {
                c.escape_default().collect()
            } else {
                vec![c]
            }
        })
        .collect();
    if s.is_empty() {
        String::new()
    } else {
        format!("; its last output: {}{s}", if clipped { "..." } else { "" })
    }
}

/// The parent's side: runs case `index` of the scenario `file` (already validated against the
/// FMU) in a worker process on the FMU unpacked in `fmu`, within `limits`. Whatever the worker
/// does, this returns the case's run: its result, or an error saying what happened.
pub fn run_case(
    file: &Path,
    fmu: &gearphase_master::Unpacked,
    index: usize,
    case: &gearphase::scenario::Case,
    limits: Limits,
) -> CaseRun {
    match run_case_inner(file, fmu, index, case, limits) {
        Ok(r) => r,
        Err(e) => gearphase::scenario::run::failed(case, format!("{e:#}")),
    }
}

fn run_case_inner(
    file: &Path,
    fmu: &gearphase_master::Unpacked,
    index: usize,
    case: &gearphase::scenario::Case,
    limits: Limits,
) -> anyhow::Result<CaseRun> {
    let w = Worker::new(fmu)?;
    let (result, log) = (&w.result, &w.log);
    let mut cmd = w.command();
    // Values as `--flag=value` and the file after `--`: a name or path may start with `-`.
    cmd.arg(format!("--case={index}"))
        .arg(format!("--name={}", case.name))
        .arg(format!("--call-timeout={}", limits.call_s))
        .arg("--")
        .arg(file);
    let Some(status) = wait_within(cmd, log, Duration::from_secs_f64(limits.case_s))? else {
        return Err(anyhow!(
            "the case did not end within {} s (the per-case limit, --case-timeout); its \
             FMU's process was killed{}",
            gearphase::schema::fmt_number(limits.case_s),
            log.tail()
        ));
    };
    let how = || how_ended(&status);
    if let Ok(why) = std::fs::read_to_string(result.with_extension("timeout")) {
        let mut run = std::fs::read(result.with_extension("partial"))
            .ok()
            .and_then(|b| decode(&b).ok())
            .unwrap_or_else(|| gearphase::scenario::run::failed(case, String::new()));
        run.error = Some(format!("{why}{}", log.tail()));
        return Ok(run);
    }
    if let Ok(bytes) = std::fs::read(result) {
        return decode(&bytes).context("the worker's result is malformed");
    }
    if let Some(mut run) = std::fs::read(result.with_extension("partial"))
        .ok()
        .and_then(|b| decode(&b).ok())
    {
        // Judged, then lost in the freeing: the verdicts stand, the case is an error.
        run.error = Some(format!(
            "the FMU's process {} after the case ran, in fmi2Terminate or fmi2FreeInstance{}",
            how(),
            log.tail()
        ));
        return Ok(run);
    }
    Err(anyhow!(
        "the FMU's process {} before the case was judged{}",
        how(),
        log.tail()
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The encoding round-trips every value bit for bit (NaN, infinities, -0) and refuses
    /// truncated or padded data.
    #[test]
    fn encoding_round_trips() {
        let run = CaseRun {
            columns: vec!["time".into(), "dte".into()],
            rows: vec![
                vec![0.0, f64::NAN],
                vec![1e-5, -0.0],
                vec![2e-5, f64::INFINITY],
            ],
            verdicts: vec![Verdict {
                what: "dte max over [0, 1] s".into(),
                measured: f64::NAN,
                expected: "<= 1e-6".into(),
                pass: false,
                line: 12,
                note: Some("non-finite sample (NaN) at t = 0 s".into()),
            }],
            error: Some("fmi2DoStep returned fmi2Error".into()),
        };
        let mut b = Vec::new();
        encode(&mut b, &run).unwrap();
        let back = decode(&b).unwrap();
        assert_eq!(back.columns, run.columns);
        assert_eq!(back.error, run.error);
        assert_eq!(back.verdicts[0].note, run.verdicts[0].note);
        assert!(back.verdicts[0].measured.is_nan());
        for (a, b) in back.rows.iter().flatten().zip(run.rows.iter().flatten()) {
            assert_eq!(a.to_bits(), b.to_bits());
        }
        assert!(decode(&b[..b.len() - 1]).is_err());
        let mut long = b.clone();
        long.push(0);
        assert!(decode(&long).is_err());
        // A count beyond the data is refused before any allocation.
        let mut huge = MAGIC.to_vec();
        huge.extend_from_slice(&u64::MAX.to_le_bytes());
        assert!(decode(&huge).is_err());
    }
}
