//! Editor tooling, language server: scripted sessions driven in-process over `Connection::memory()`.

use lsp_server::{Connection, Message, Notification, Request, RequestId, Response};
use serde_json::{Value, json};
use std::thread::JoinHandle;
use std::time::Duration;

/// A valid scenario whose workcell name holds non-ASCII text (2 bytes and
/// 1 UTF-16 unit for `é`, 4 bytes and 2 units for `𝔸`).
const GOOD: &str = r#"workcell "é𝔸 cell" {
    extent x 0 cm .. 100 cm, y 0 cm .. 100 cm, z 0 cm .. 100 cm
    cell 10 cm
}
param s in 0 .. 1 start 0.5
sensor cam: depth {
    image 64 x 48 px
    fov 57 deg x 43 deg
    range 10 cm .. 300 cm
    resolution 2 cm
    mount circle centre (50 cm, 50 cm, 50 cm) radius 80 cm normal z at s
    look at (50 cm, 50 cm, 0 cm)
}
robot arm {
    base at (50 cm, 50 cm, 0 cm)
    dh standard {
        q1:    0 cm     90 deg    30 cm    0 deg
        q2:    30 cm    0 deg     0 cm     0 deg
    }
    links {
        1: capsule radius 5 cm
        2: capsule radius 5 cm
    }
    joints {
        q1 in -180 deg .. 180 deg
        q2 in 0 deg .. 90 deg
    }
    sample grid 6 x 3
}
"#;

struct Client {
    connection: Connection,
    server: Option<JoinHandle<Result<(), String>>>,
    next_id: i32,
}

impl Client {
    fn start() -> Client {
        let (server_side, client_side) = Connection::memory();
        let server = std::thread::spawn(move || cellc::lsp::serve(&server_side));
        let mut client = Client {
            connection: client_side,
            server: Some(server),
            next_id: 0,
        };
        let init = client.request("initialize", json!({"capabilities": {}}));
        assert!(
            init["capabilities"]["hoverProvider"]
                .as_bool()
                .unwrap_or(false)
        );
        client.notify("initialized", json!({}));
        client
    }

    fn notify(&self, method: &str, params: Value) {
        let n = Notification::new(method.to_string(), params);
        self.connection.sender.send(n.into()).expect("server alive");
    }

    fn receive(&self) -> Message {
        self.connection
            .receiver
            .recv_timeout(Duration::from_secs(20))
            .expect("a message from the server")
    }

    fn raw_request(&mut self, method: &str, params: Value) -> Response {
        self.next_id += 1;
        let id = RequestId::from(self.next_id);
        let r = Request::new(id.clone(), method.to_string(), params);
        self.connection.sender.send(r.into()).expect("server alive");
        loop {
            if let Message::Response(response) = self.receive()
                && response.id == id
            {
                return response;
            }
        }
    }

    fn request(&mut self, method: &str, params: Value) -> Value {
        match self.raw_request(method, params).response_result {
            Ok(value) => value,
            Err(error) => panic!("{method}: {error:?}"),
        }
    }

    /// The next published diagnostics (other messages are skipped).
    fn diagnostics(&self) -> (String, Vec<Value>) {
        loop {
            if let Message::Notification(n) = self.receive()
                && n.method == "textDocument/publishDiagnostics"
            {
                let list = n.params["diagnostics"]
                    .as_array()
                    .cloned()
                    .unwrap_or_default();
                return (n.params["uri"].as_str().unwrap_or("").to_string(), list);
            }
        }
    }

    fn open(&self, uri: &str, text: &str) {
        self.notify(
            "textDocument/didOpen",
            json!({"textDocument": {"uri": uri, "languageId": "cell", "version": 1, "text": text}}),
        );
    }

    fn change(&self, uri: &str, version: i32, text: &str) {
        self.notify(
            "textDocument/didChange",
            json!({"textDocument": {"uri": uri, "version": version}, "contentChanges": [{"text": text}]}),
        );
    }

    fn shutdown(mut self) {
        let result = self.request("shutdown", Value::Null);
        assert_eq!(result, Value::Null);
        self.notify("exit", Value::Null);
        let outcome = self
            .server
            .take()
            .expect("running")
            .join()
            .expect("no panic");
        assert_eq!(outcome, Ok(()));
    }
}

fn at(uri: &str, line: u32, character: u32) -> Value {
    json!({"textDocument": {"uri": uri}, "position": {"line": line, "character": character}})
}

/// The LSP position (line, UTF-16 column) of the first `needle` in `text`.
fn position_of(text: &str, needle: &str) -> (u32, u32) {
    let offset = text.find(needle).expect("needle in text");
    let line_start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let line = text[..offset].matches('\n').count() as u32;
    let column = text[line_start..offset].encode_utf16().count() as u32;
    (line, column)
}

const URI: &str = "file:///nonexistent/cellc-lsp-test/main.cell";

#[test]
fn scripted_session() {
    let mut client = Client::start();

    // A syntax error after non-ASCII text on its line: the column is in
    // UTF-16 units: 22 before `bogus` on its line, where there are 25 bytes.
    let broken = GOOD.replace("cell\" {", "cell\" { bogus");
    client.open(URI, &broken);
    let (uri, list) = client.diagnostics();
    assert_eq!(uri, URI);
    assert_eq!(list.len(), 1, "{list:?}");
    let d = &list[0];
    let (line, column) = position_of(&broken, "bogus");
    assert_eq!((line, column), (0, 22));
    assert_eq!(broken.find("bogus"), Some(25));
    assert_eq!(
        d["range"]["start"],
        json!({"line": line, "character": column})
    );
    assert_eq!(
        d["range"]["end"],
        json!({"line": line, "character": column + 5})
    );
    assert_eq!(d["code"], "cell::syntax::unexpected");
    assert_eq!(d["severity"], 1);
    assert!(
        d["message"]
            .as_str()
            .unwrap()
            .contains("unexpected `bogus`")
    );
    assert!(d["message"].as_str().unwrap().contains("\nhelp: expected"));
    let related = d["relatedInformation"]
        .as_array()
        .expect("help as related information");
    assert!(
        related
            .iter()
            .any(|r| r["message"].as_str().unwrap().starts_with("help: "))
    );

    // Syntax errors first: a semantic error waits until the text parses.
    let both = broken.replace("resolution 2 cm", "resolution 2");
    client.change(URI, 2, &both);
    let (_, list) = client.diagnostics();
    assert_eq!(list.len(), 1, "{list:?}");
    assert_eq!(list[0]["code"], "cell::syntax::unexpected");
    let semantic = GOOD.replace("resolution 2 cm", "resolution 2");
    client.change(URI, 2, &semantic);
    let (_, list) = client.diagnostics();
    assert_eq!(list.len(), 1, "{list:?}");
    assert_eq!(list[0]["code"], "cell::check::missing_unit");
    let (line, column) = position_of(&semantic, "2\n");
    assert_eq!(
        list[0]["range"]["start"],
        json!({"line": line, "character": column})
    );

    // Fixed: an empty list.
    client.change(URI, 2, GOOD);
    let (_, list) = client.diagnostics();
    assert!(list.is_empty(), "{list:?}");

    // A semantic error with a secondary label: a parameter declared twice.
    let twice = format!("{GOOD}param s in 0 .. 2\n");
    client.change(URI, 3, &twice);
    let (_, list) = client.diagnostics();
    assert!(!list.is_empty());
    assert!(
        list.iter()
            .all(|d| d["code"].as_str().unwrap().starts_with("cell::"))
    );
    client.change(URI, 4, GOOD);
    assert!(client.diagnostics().1.is_empty());

    // Hover on a parameter's use: its kind and SI values.
    let (line, column) = position_of(GOOD, "at s\n");
    let hover = client.request("textDocument/hover", at(URI, line, column + 3));
    let text = hover["contents"]["value"].as_str().expect("markdown");
    assert!(
        text.starts_with("**parameter** `s` in [0, 1], start 0.5"),
        "{text}"
    );
    // Hover on the sensor name: its resolved optics in SI.
    let (line, column) = position_of(GOOD, "cam:");
    let hover = client.request("textDocument/hover", at(URI, line, column + 1));
    let text = hover["contents"]["value"].as_str().expect("markdown");
    assert!(text.starts_with("**sensor** `cam`"), "{text}");
    assert!(text.contains("\"fov_h_rad\": 0.99483"), "{text}");
    // Hover on a quantity: converted to SI.
    let (line, column) = position_of(GOOD, "80 cm");
    let hover = client.request("textDocument/hover", at(URI, line, column + 3));
    assert_eq!(hover["contents"]["value"], "length: `80 cm` = `0.8 m`");
    assert_eq!(
        hover["range"],
        json!({"start": {"line": line, "character": column}, "end": {"line": line, "character": column + 5}})
    );
    // Hover on nothing in particular.
    let hover = client.request("textDocument/hover", at(URI, 3, 0));
    assert_eq!(hover, Value::Null);

    // Go to definition of `s` in the mount: the name in `param s`.
    let (line, column) = position_of(GOOD, "at s\n");
    let definition = client.request("textDocument/definition", at(URI, line, column + 3));
    let (dl, dc) = position_of(GOOD, "s in 0");
    assert_eq!(definition["uri"], URI);
    assert_eq!(
        definition["range"],
        json!({"start": {"line": dl, "character": dc}, "end": {"line": dl, "character": dc + 1}})
    );

    // The outline.
    let symbols = client.request(
        "textDocument/documentSymbol",
        json!({"textDocument": {"uri": URI}}),
    );
    let names: Vec<&str> = symbols
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, vec!["é𝔸 cell", "s", "cam", "arm"]);

    // Completion: keywords, units and declared names.
    let items = client.request("textDocument/completion", at(URI, 4, 0));
    let labels: Vec<&str> = items
        .as_array()
        .unwrap()
        .iter()
        .map(|i| i["label"].as_str().unwrap())
        .collect();
    for wanted in ["sensor", "mount", "cm", "s", "cam"] {
        assert!(labels.contains(&wanted), "{wanted} missing from {labels:?}");
    }

    // Formatting: one edit to the canonical text.
    let messy = GOOD
        .replace("cell 10 cm", "cell   10cm")
        .replace("param s in 0 .. 1", "param s in 0..1");
    client.change(URI, 5, &messy);
    assert!(client.diagnostics().1.is_empty());
    let edits = client.request(
        "textDocument/formatting",
        json!({"textDocument": {"uri": URI}, "options": {"tabSize": 4, "insertSpaces": true}}),
    );
    let edits = edits.as_array().unwrap();
    assert_eq!(edits.len(), 1);
    assert_eq!(edits[0]["newText"], GOOD);

    client.shutdown();
}

#[test]
fn bad_requests_get_errors_and_the_server_keeps_running() {
    let mut client = Client::start();
    // An unknown method, malformed parameters, a document never opened.
    let r = client.raw_request("textDocument/rename", json!({}));
    assert_eq!(r.response_result.expect_err("error").code, -32601);
    let r = client.raw_request("textDocument/hover", json!({"nonsense": true}));
    assert_eq!(r.response_result.expect_err("error").code, -32602);
    let r = client.raw_request("textDocument/hover", at("file:///never/opened.cell", 0, 0));
    assert!(r.response_result.is_err());
    // Malformed notifications and positions far outside the text.
    client.notify("textDocument/didChange", json!({"garbage": 1}));
    client.open(URI, "sensor \u{1F600} ✓ {{{{ ((((\n\"unterminated");
    let (_, list) = client.diagnostics();
    assert!(!list.is_empty());
    for (line, character) in [(0, 7), (0, 8), (0, 9), (1, 99), (99, 0)] {
        let r = client.raw_request("textDocument/hover", at(URI, line, character));
        assert!(r.response_result.is_ok(), "{r:?}");
        let r = client.raw_request("textDocument/definition", at(URI, line, character));
        assert!(r.response_result.is_ok(), "{r:?}");
    }
    // Formatting a file with syntax errors is refused, not attempted.
    let r = client.raw_request(
        "textDocument/formatting",
        json!({"textDocument": {"uri": URI}, "options": {"tabSize": 4, "insertSpaces": true}}),
    );
    assert!(
        r.response_result
            .expect_err("refused")
            .message
            .contains("syntax error")
    );
    // Still answering.
    client.change(URI, 2, GOOD);
    assert!(client.diagnostics().1.is_empty());
    client.shutdown();
}

#[test]
fn diagnostics_of_used_files_point_into_them() {
    let dir = std::env::temp_dir().join(format!("cellc-lsp-use-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let shared = dir.join("optics.cell");
    std::fs::write(&shared, "param t in 0 .. 1 start 0.5\nparam t in 0 .. 1\n").unwrap();
    let main = dir.join("main.cell");
    let text = format!("use \"optics.cell\"\n{GOOD}constraint t <= 1\n");
    let uri = format!("file://{}", main.display());
    let mut client = Client::start();
    client.open(&uri, &text);
    let (_, list) = client.diagnostics();
    let in_used: Vec<&Value> = list
        .iter()
        .filter(|d| d["message"].as_str().unwrap().starts_with("in `"))
        .collect();
    assert!(!in_used.is_empty(), "{list:?}");
    for d in in_used {
        // Shown on the `use` line of the edited file ...
        assert_eq!(d["range"]["start"]["line"], 0);
        // ... and located in the used file by related information.
        let related = d["relatedInformation"].as_array().unwrap();
        let shared_uri = format!("file://{}", shared.display());
        assert!(
            related
                .iter()
                .any(|r| r["location"]["uri"] == shared_uri.as_str()),
            "{related:?}"
        );
    }
    // Go to definition of a name declared in the used file: both
    // declarations, in the used file.
    let (line, column) = position_of(&text, "t <= 1");
    let definition = client.request("textDocument/definition", at(&uri, line, column));
    let locations = definition.as_array().expect("two declarations");
    assert_eq!(locations.len(), 2);
    let shared_uri = format!("file://{}", shared.display());
    assert!(locations.iter().all(|l| l["uri"] == shared_uri.as_str()));
    assert_eq!(
        locations[1]["range"]["start"],
        json!({"line": 1, "character": 6})
    );
    client.shutdown();
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn hover_and_outline_on_the_quickstart_scenario() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/quickstart.cell");
    let text = std::fs::read_to_string(&path).unwrap();
    let uri = format!("file://{}", path.display());
    let mut client = Client::start();
    client.open(&uri, &text);
    assert!(client.diagnostics().1.is_empty());
    let mut hover = |needle: &str| {
        let (line, column) = position_of(&text, needle);
        let h = client.request("textDocument/hover", at(&uri, line, column));
        h["contents"]["value"].as_str().unwrap_or("").to_string()
    };
    let robot = hover("arm {");
    assert!(
        robot.starts_with("**robot** `arm`")
            && robot.contains("| `q1` | revolute | -180 deg .. 180 deg |")
            && robot.contains("base at (0.6, 0.75, 0) m"),
        "{robot}"
    );
    let wall = hover("screen");
    assert!(
        wall.starts_with("**obstacle** `screen`") && wall.contains("\"type\": \"box\""),
        "{wall}"
    );
    let occupancy = hover("operator");
    assert!(
        occupancy.starts_with("**occupancy** `operator`")
            && occupancy.contains("\"peak\": 0.062")
            && occupancy.contains("\"thickness_m\": 0.3"),
        "{occupancy}"
    );
    let joint = hover("q2 in");
    assert!(
        joint.starts_with("**joint** `q2`") && joint.contains("1.5707963267948966"),
        "{joint}"
    );
    let angle = hover("90 deg");
    assert!(
        angle.starts_with("angle: `90 deg` = `1.5707963267948966 rad`"),
        "{angle}"
    );

    let symbols = client.request(
        "textDocument/documentSymbol",
        json!({"textDocument": {"uri": uri}}),
    );
    let robot = symbols
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["name"] == "arm")
        .expect("the robot in the outline");
    let joints: Vec<&str> = robot["children"]
        .as_array()
        .unwrap()
        .iter()
        .map(|j| j["name"].as_str().unwrap())
        .collect();
    assert_eq!(joints, vec!["q1", "q2"]);
    client.shutdown();
}

/// A robot read from a URDF file: hover on its name or its file shows its
/// joints with the scenario's ranges and the file's limits; go to
/// definition on the file's name opens the file.
#[test]
fn hover_and_definition_on_a_urdf_robot() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios/urdf-loading-station.cell");
    let text = std::fs::read_to_string(&path).unwrap();
    let uri = format!("file://{}", path.display());
    let mut client = Client::start();
    client.open(&uri, &text);
    assert!(
        client.diagnostics().1.iter().all(|d| d["severity"] != 1),
        "no errors"
    );
    for needle in ["arm from", "cellc_arm.urdf\""] {
        let (line, column) = position_of(&text, needle);
        let h = client.request("textDocument/hover", at(&uri, line, column + 1));
        let markdown = h["contents"]["value"].as_str().unwrap_or("").to_string();
        assert!(
            markdown.contains("**robot** `arm` from `robots/cellc_arm/urdf/cellc_arm.urdf`"),
            "{markdown}"
        );
        assert!(
            markdown.contains(
                "| `shoulder_lift_joint` | revolute | -180 deg .. 0 deg | -360 deg .. 360 deg |"
            ),
            "{markdown}"
        );
        assert!(
            markdown.contains("| `tool0_fixed_joint` | fixed |"),
            "{markdown}"
        );
        assert!(markdown.contains("task `robots/cellc_arm/pick-place.csv`: 11 configurations over 12 s, 80% of the time"), "{markdown}");
    }
    let (line, column) = position_of(&text, "cellc_arm.urdf\"");
    let definition = client.request("textDocument/definition", at(&uri, line, column));
    let target = definition["uri"].as_str().unwrap_or("");
    assert!(
        target.ends_with("scenarios/robots/cellc_arm/urdf/cellc_arm.urdf"),
        "{definition}"
    );
    let (line, column) = position_of(&text, "loading-jig.stl");
    let definition = client.request("textDocument/definition", at(&uri, line, column));
    assert!(
        definition["uri"]
            .as_str()
            .unwrap_or("")
            .ends_with("scenarios/fixtures/loading-jig.stl"),
        "{definition}"
    );
    client.shutdown();
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(24))]
    /// Any text and any position: every request gets an answer that is not
    /// an internal error, and the server shuts down cleanly.
    #[test]
    fn any_text_any_position_never_crashes(
        text in "[ \t\n#{}(),;:.a-z0-9\"é𝔸+*-]{0,200}",
        prefix_of_good in 0usize..600,
        positions in proptest::collection::vec((0u32..20, 0u32..60), 1..6),
    ) {
        let mut cut = prefix_of_good.min(GOOD.len());
        while !GOOD.is_char_boundary(cut) {
            cut -= 1;
        }
        let document = format!("{}{text}", &GOOD[..cut]);
        let mut client = Client::start();
        client.open(URI, &document);
        let _ = client.diagnostics();
        for (line, character) in positions {
            for method in ["textDocument/hover", "textDocument/definition", "textDocument/completion"] {
                let r = client.raw_request(method, at(URI, line, character));
                if let Err(e) = &r.response_result {
                    proptest::prop_assert!(e.code != -32603, "{method}: {e:?}");
                }
            }
        }
        let r = client.raw_request("textDocument/documentSymbol", json!({"textDocument": {"uri": URI}}));
        proptest::prop_assert!(r.response_result.is_ok());
        let r = client.raw_request(
            "textDocument/formatting",
            json!({"textDocument": {"uri": URI}, "options": {"tabSize": 4, "insertSpaces": true}}),
        );
        if let Err(e) = &r.response_result {
            proptest::prop_assert!(e.code != -32603, "formatting: {e:?}");
        }
        client.shutdown();
    }
}
