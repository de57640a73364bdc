//! One `log` backend for every node: lines on stderr, and the same lines on `/rosout` once the
//! node exists (so `ros2 topic echo /rosout` and rqt_console see them).

use std::io::Write;
use std::sync::OnceLock;

use ros2_client::log::LogLevel;
use ros2_client::rosout::{NodeLoggingHandle, RosoutRaw};

struct SuiteLogger {
    name: String,
    level: log::LevelFilter,
    /// For the DDS libraries (rustdds, ros2_client): off unless asked for; their lines go to
    /// stderr only, since sending them on /rosout would go through the library itself.
    dds_level: log::LevelFilter,
    rosout: OnceLock<NodeLoggingHandle>,
}

fn is_dds(target: &str) -> bool {
    target.starts_with("rustdds") || target.starts_with("ros2_client")
}

static LOGGER: OnceLock<SuiteLogger> = OnceLock::new();

impl log::Log for SuiteLogger {
    fn enabled(&self, m: &log::Metadata) -> bool {
        m.level() <= if is_dds(m.target()) { self.dds_level } else { self.level }
    }

    fn log(&self, r: &log::Record) {
        if !self.enabled(r.metadata()) {
            return;
        }
        let t = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
        let (level, secs, name) = (r.level(), t.as_secs_f64(), &self.name);
        if is_dds(r.target()) {
            // The libraries' multi-line dumps folded into one line, so that a line is a record.
            let text = r.args().to_string().replace('\n', " ");
            emit(&mut std::io::stderr(), format!("[{level}] [{secs:.6}] [{name}] [{}]: {text}\n", r.target()));
            return;
        }
        emit(&mut std::io::stderr(), format!("[{level}] [{secs:.6}] [{name}]: {}\n", r.args()));
        if let Some(h) = self.rosout.get() {
            let level = match r.level() {
                log::Level::Error => LogLevel::Error,
                log::Level::Warn => LogLevel::Warn,
                log::Level::Info => LogLevel::Info,
                _ => LogLevel::Debug,
            };
            h.rosout_raw(
                ros2_client::builtin_interfaces::Time::now(),
                level,
                &self.name,
                &r.args().to_string(),
                r.file().unwrap_or(""),
                "",
                r.line().unwrap_or(0),
            );
        }
    }

    fn flush(&self) {
        let _ = std::io::stderr().flush();
    }
}

/// One write per line: the nodes of suite.sh share one stderr, where a line written in pieces
/// interleaves with another process's (a write of up to PIPE_BUF bytes to a pipe is atomic).
fn emit(out: &mut impl Write, line: String) {
    let _ = out.write_all(line.as_bytes());
}

/// Installs the logger: `level` for the node's own lines, `dds_level` for the DDS libraries'
/// (debug, info, warn, error; default info for the node's, off for the libraries').
pub fn init(node_name: &str, level: Option<&str>, dds_level: Option<&str>) {
    let parse = |l: Option<&str>, default| match l.map(str::to_ascii_lowercase).as_deref() {
        Some("debug") => log::LevelFilter::Debug,
        Some("info") => log::LevelFilter::Info,
        Some("warn") => log::LevelFilter::Warn,
        Some("error") | Some("fatal") => log::LevelFilter::Error,
        _ => default,
    };
    let level = parse(level, log::LevelFilter::Info);
    let dds_level = parse(dds_level, log::LevelFilter::Off);
    let logger = LOGGER.get_or_init(|| SuiteLogger {
        name: node_name.trim_start_matches('/').replace('/', "."),
        level,
        dds_level,
        rosout: OnceLock::new(),
    });
    if log::set_logger(logger).is_ok() {
        log::set_max_level(level.max(dds_level));
    }
}

/// From now on, log lines go to `/rosout` too.
pub fn attach_rosout(handle: NodeLoggingHandle) {
    if let Some(l) = LOGGER.get() {
        let _ = l.rosout.set(handle);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Counts the writes it is given, as the kernel would see them.
    #[derive(Default)]
    struct Writes(Vec<Vec<u8>>);

    impl Write for Writes {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            self.0.push(buf.to_vec());
            Ok(buf.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn a_log_line_is_one_write() {
        let mut out = Writes::default();
        let (level, secs) = (log::Level::Info, 1798052182.375717);
        emit(&mut out, format!("[{level}] [{secs:.6}] [trajectory_generator]: goal {} accepted\n", 3));
        assert_eq!(out.0.len(), 1, "written in pieces: {:?}", out.0);
        assert_eq!(out.0[0], b"[INFO] [1798052182.375717] [trajectory_generator]: goal 3 accepted\n");
    }
}
