//! The one error line: `error: ...` on stderr and, with `--json`, `{"error": "..."}` as the last
//! line of stdout (used by `main` and by the interrupt handler).

/// With `--json`, the error as the last line of stdout: `{"error": "..."}`.
pub fn json_error(json: bool, msg: &str) {
    if json {
        use std::io::Write;
        let line = serde_json::json!({ "error": msg }).to_string();
        let _ = writeln!(std::io::stdout().lock(), "{line}");
    }
}

/// An error and its causes on one line, each cause once: a cause whose text the message
/// already holds (a wrapper that prints its source, such as `json: {0}` over the JSON error)
/// is not repeated.
pub fn one_line(e: &anyhow::Error) -> String {
    let mut msg = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !msg.contains(&c) {
            msg.push_str(": ");
            msg.push_str(&c);
        }
    }
    msg.replace('\n', " ")
}
