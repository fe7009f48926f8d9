//! Benchmark of the editor tooling, printing figures: `cellc fmt` on the paper's scenarios and on a large file, and the language server's reply time to a change and to a hover.
//! Run with `cargo bench --bench editor`.

use cellc::fmt::format_source;
use lsp_server::{Connection, Message, Notification, Request, RequestId};
use serde_json::json;
use std::path::Path;
use std::time::{Duration, Instant};

/// Median wall time of `runs` calls, in milliseconds.
fn median_ms(runs: usize, mut f: impl FnMut()) -> f64 {
    let mut times: Vec<f64> = (0..runs)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[runs / 2]
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let paper = root.join("scenarios/paper/b-two-sensors.cell");
    let text = std::fs::read_to_string(&paper).expect("scenario");
    let ms = median_ms(51, || {
        format_source(&text).expect("formats");
    });
    println!(
        "fmt scenarios/paper/b-two-sensors.cell ({} bytes): {ms:.3} ms (median of 51)",
        text.len()
    );

    // 2000 sensors with their parameters, written untidily: about 1 MB.
    let mut big =
        String::from("workcell { extent x 0 m..10 m, y 0 m..10 m, z 0 m..3 m; cell 10 cm }\n");
    for i in 0..2000 {
        big.push_str(&format!(
            "param  s{i} in 0..1 start 0.5   # where sensor {i} sits\nsensor c{i}: depth {{ image 64 x 48 px; fov 57deg x 43deg; range 10 cm..300 cm\n resolution 2 cm; mount circle centre (5 m, 5 m, 2 m) radius 3 m normal z at s{i}; look at (5 m, 5 m, 0 m) }}\n"
        ));
    }
    let ms = median_ms(5, || {
        format_source(&big).expect("formats");
    });
    println!(
        "fmt of a {:.1} MB file with 4001 items: {ms:.1} ms (median of 5)",
        big.len() as f64 / 1e6
    );

    // The language server, in-process: didChange -> publishDiagnostics, and hover.
    let (server, client) = Connection::memory();
    let thread = std::thread::spawn(move || cellc::lsp::serve(&server));
    let send = |m: Message| client.sender.send(m).expect("server alive");
    let recv = || {
        client
            .receiver
            .recv_timeout(Duration::from_secs(60))
            .expect("reply")
    };
    send(
        Request::new(
            RequestId::from(0),
            "initialize".into(),
            json!({"capabilities": {}}),
        )
        .into(),
    );
    recv();
    send(Notification::new("initialized".into(), json!({})).into());
    let uri = format!("file://{}", paper.display());
    send(
        Notification::new(
            "textDocument/didOpen".into(),
            json!({"textDocument": {"uri": uri, "languageId": "cell", "version": 0, "text": text}}),
        )
        .into(),
    );
    recv();
    let mut version = 0;
    let ms = median_ms(21, || {
        version += 1;
        send(
            Notification::new(
                "textDocument/didChange".into(),
                json!({"textDocument": {"uri": uri, "version": version}, "contentChanges": [{"text": text}]}),
            )
            .into(),
        );
        recv();
    });
    println!("lsp didChange -> diagnostics on b-two-sensors.cell: {ms:.2} ms (median of 21)");
    let line = text
        .lines()
        .position(|l| l.contains("mount"))
        .expect("a mount") as u32;
    let mut id = 0;
    let ms = median_ms(51, || {
        id += 1;
        send(
            Request::new(
                RequestId::from(id),
                "textDocument/hover".into(),
                json!({"textDocument": {"uri": uri}, "position": {"line": line, "character": 10}}),
            )
            .into(),
        );
        recv();
    });
    println!("lsp hover: {ms:.3} ms (median of 51)");
    send(Request::new(RequestId::from(-1), "shutdown".into(), json!(null)).into());
    recv();
    send(Notification::new("exit".into(), json!(null)).into());
    let _ = thread.join();
}
