//! `cellc solve --evaluator CMD`: J from an external process that speaks
//! the protocol of `cellc eval --stdin` (docs/scale.md). Each evaluation
//! is one JSON line `{"id": N, "s_si": [...]}` to the process's stdin; the
//! replies may come back in any order (a pool answers as its workers
//! finish) and are matched by `id`. The solver evaluates a poll's points
//! in parallel and reduces them in its own fixed order, and each J comes
//! back bit for bit (JSON numbers round-trip exactly), so the result is
//! the local solve's whatever the pool does (tests/scale.rs).

use crate::solve::Objective;
use serde_json::{Value, json};
use std::collections::HashMap;
use std::io::{BufRead, BufReader, Write};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Sender, channel};
use std::sync::{Arc, Mutex};

/// What a waiting evaluation receives: J, or why there is none.
type Reply = Result<f64, String>;

/// The external evaluator process and the evaluations waiting on it.
pub struct External {
    child: Mutex<Child>,
    /// `None` once closed (when the solve is done).
    input: Mutex<Option<ChildStdin>>,
    waiting: Arc<Mutex<HashMap<u64, Sender<Reply>>>>,
    next_id: AtomicU64,
    failure: Failure,
    /// Set when this side closes the process (its end of output is then
    /// expected, not a failure).
    closing: Arc<AtomicBool>,
}

/// The process died or answered for another scenario: every evaluation
/// then fails with the first reason, and the solve stops. Shared by the
/// reader thread and the evaluations.
#[derive(Clone)]
struct Failure {
    failed: Arc<AtomicBool>,
    reason: Arc<Mutex<Option<String>>>,
    stop: Option<Arc<AtomicBool>>,
}

impl Failure {
    /// Records `message` (unless a reason is already there), stops the
    /// solve, and returns `message`.
    fn fail(&self, message: String) -> String {
        if let Ok(mut r) = self.reason.lock() {
            r.get_or_insert(message.clone());
        }
        self.failed.store(true, Ordering::SeqCst);
        if let Some(stop) = &self.stop {
            stop.store(true, Ordering::SeqCst);
        }
        message
    }

    fn has_failed(&self) -> bool {
        self.failed.load(Ordering::SeqCst)
    }

    /// The first reason, once failed.
    fn reason(&self) -> Option<String> {
        if !self.has_failed() {
            return None;
        }
        self.reason.lock().ok().and_then(|r| r.clone())
    }
}

impl External {
    /// Starts `command` (run by `sh -c`). Replies whose `run.scenario`
    /// differs from `scenario_hash` fail the solve: the evaluator would
    /// compute another J.
    pub fn start(
        command: &str,
        scenario_hash: &str,
        stop: Option<Arc<AtomicBool>>,
    ) -> Result<External, String> {
        let mut shell = Command::new("sh");
        shell.arg("-c").arg(command);
        // Its own process group: a Ctrl-C at the terminal reaches the
        // solve (which stops cleanly and then closes the evaluator), not
        // the evaluator and its workers.
        #[cfg(unix)]
        std::os::unix::process::CommandExt::process_group(&mut shell, 0);
        let mut child = shell
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .map_err(|e| format!("starting the evaluator `{command}`: {e}"))?;
        let input = child.stdin.take().ok_or("the evaluator has no stdin")?;
        let output = child.stdout.take().ok_or("the evaluator has no stdout")?;
        let waiting: Arc<Mutex<HashMap<u64, Sender<Reply>>>> = Arc::default();
        let failure = Failure {
            failed: Arc::default(),
            reason: Arc::default(),
            stop,
        };
        let closing = Arc::new(AtomicBool::new(false));
        {
            let (waiting, failure, closing) = (waiting.clone(), failure.clone(), closing.clone());
            let expected = scenario_hash.to_string();
            std::thread::spawn(move || {
                for line in BufReader::new(output).lines() {
                    let Ok(line) = line else { break };
                    if line.trim().is_empty() {
                        continue;
                    }
                    match parse_reply(&line, &expected) {
                        Ok((id, reply)) => {
                            let sender = waiting.lock().ok().and_then(|mut w| w.remove(&id));
                            if let Some(sender) = sender {
                                let _ = sender.send(reply);
                            }
                        }
                        Err(message) => {
                            failure.fail(message);
                            break;
                        }
                    }
                }
                if closing.load(Ordering::SeqCst) {
                    return;
                }
                if !failure.has_failed() {
                    failure.fail("the evaluator closed its output".into());
                }
                // Whoever still waits learns it now.
                if let Ok(mut w) = waiting.lock() {
                    let message = failure.reason().unwrap_or_default();
                    for (_, sender) in w.drain() {
                        let _ = sender.send(Err(message.clone()));
                    }
                }
            });
        }
        Ok(External {
            child: Mutex::new(child),
            input: Mutex::new(Some(input)),
            waiting,
            next_id: AtomicU64::new(0),
            failure,
            closing,
        })
    }

    /// The flag that is set when the evaluator fails (a checkpoint written
    /// after it would record its failures as the problem's).
    pub fn failed_flag(&self) -> Arc<AtomicBool> {
        self.failure.failed.clone()
    }

    /// Why the evaluator failed, if it did.
    pub fn failure(&self) -> Option<String> {
        self.failure.reason()
    }
}

impl Drop for External {
    fn drop(&mut self) {
        // Closing its stdin ends `cellc eval --stdin` (and a pool's driver).
        self.closing.store(true, Ordering::SeqCst);
        if let Ok(mut input) = self.input.lock() {
            input.take();
        }
        if let Ok(mut child) = self.child.lock() {
            wait_briefly(&mut child);
        }
    }
}

/// Waits for the evaluator to exit after its input closed (up to 10 s,
/// then ends its whole process group: the shell, a pool's driver and its
/// workers).
fn wait_briefly(child: &mut Child) {
    for _ in 0..100 {
        if let Ok(Some(_)) = child.try_wait() {
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    #[cfg(unix)]
    let _ = Command::new("kill")
        .arg("-TERM")
        .arg("--")
        .arg(format!("-{}", child.id()))
        .status();
    let _ = child.kill();
    let _ = child.wait();
}

/// One reply line: its id and J (or the evaluation's error). A reply for
/// another scenario, or one without an id, is an error of the whole
/// evaluator.
fn parse_reply(line: &str, expected: &str) -> Result<(u64, Reply), String> {
    let value: Value = serde_json::from_str(line)
        .map_err(|e| format!("the evaluator wrote a line that is not JSON ({e}): {line}"))?;
    let id = value
        .get("id")
        .and_then(Value::as_u64)
        .ok_or_else(|| format!("the evaluator wrote a reply without the request's id: {line}"))?;
    match value.pointer("/run/scenario").and_then(Value::as_str) {
        Some(hash) if hash == expected => {}
        Some(hash) => {
            return Err(format!(
                "the evaluator evaluates another scenario or resolution (its hash {hash}, this solve's {expected}): give it the same file and the same --cell-size, --image-size and --model"
            ));
        }
        None => {
            return Err(format!(
                "the evaluator's reply does not say what it evaluated (`run.scenario`, as `cellc eval --stdin` writes it): {line}"
            ));
        }
    }
    if let Some(error) = value.get("error") {
        return Ok((id, Err(error.as_str().unwrap_or("error").to_string())));
    }
    match value.get("J") {
        Some(Value::Number(n)) => match n.as_f64() {
            Some(j) => Ok((id, Ok(j))),
            None => Err(format!("the evaluator's J is not a number: {line}")),
        },
        // JSON has no NaN or infinity: a J that is not finite comes back
        // as null, a failed evaluation.
        Some(Value::Null) => Ok((id, Err("J is not finite".into()))),
        _ => Err(format!("the evaluator's reply has no J: {line}")),
    }
}

impl Objective for External {
    fn evaluate(&self, s: &[f64]) -> Result<f64, String> {
        let id = self.next_id.fetch_add(1, Ordering::Relaxed);
        let (sender, receiver) = channel();
        {
            // Registered, then the failure checked under the same lock: the
            // reader sets `failed` before it drains the waiting list under
            // it, so either this request is drained or the failure is seen.
            let mut waiting = self
                .waiting
                .lock()
                .map_err(|_| "the evaluator's state is poisoned")?;
            if self.failure.has_failed() {
                return Err(self
                    .failure()
                    .unwrap_or_else(|| "the evaluator failed".into()));
            }
            waiting.insert(id, sender);
        }
        let line = json!({ "id": id, "s_si": s }).to_string();
        {
            let mut input = self
                .input
                .lock()
                .map_err(|_| "the evaluator's input is poisoned")?;
            let Some(input) = input.as_mut() else {
                return Err("the evaluator is closed".into());
            };
            if let Err(e) = writeln!(input, "{line}").and_then(|()| input.flush()) {
                return Err(self.failure.fail(format!("writing to the evaluator: {e}")));
            }
        }
        // Wait, and look every second whether the process is still there
        // (a pipe kept open by a grandchild would hide its death).
        loop {
            match receiver.recv_timeout(std::time::Duration::from_secs(1)) {
                Ok(reply) => return reply,
                Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                    return Err("the evaluator went away".into());
                }
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                    let exited = self
                        .child
                        .lock()
                        .ok()
                        .and_then(|mut c| c.try_wait().ok().flatten());
                    if let Some(status) = exited {
                        return Err(self
                            .failure
                            .fail(format!("the evaluator exited ({status})")));
                    }
                    if let Some(message) = self.failure() {
                        return Err(message);
                    }
                }
            }
        }
    }
}
