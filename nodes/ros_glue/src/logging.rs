//! One `log` backend for every node: lines on stderr, and the same lines on `/rosout` once the
//! node exists (so `ros2 topic echo /rosout` and rqt_console see them).

use std::io::Write;
use std::sync::OnceLock;

use ros2_client::log::LogLevel;
use ros2_client::rosout::{NodeLoggingHandle, RosoutRaw};

struct SuiteLogger {
    name: String,
    level: log::LevelFilter,
    rosout: OnceLock<NodeLoggingHandle>,
}

static LOGGER: OnceLock<SuiteLogger> = OnceLock::new();

impl log::Log for SuiteLogger {
    fn enabled(&self, m: &log::Metadata) -> bool {
        m.level() <= self.level && !m.target().starts_with("rustdds") && !m.target().starts_with("ros2_client")
    }

    fn log(&self, r: &log::Record) {
        if !self.enabled(r.metadata()) {
            return;
        }
        let t = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
        let _ = writeln!(std::io::stderr(), "[{}] [{:.6}] [{}]: {}", r.level(), t.as_secs_f64(), self.name, r.args());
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

/// Installs the logger (`level`: debug, info, warn, error; default info).
pub fn init(node_name: &str, level: Option<&str>) {
    let level = match level.map(str::to_ascii_lowercase).as_deref() {
        Some("debug") => log::LevelFilter::Debug,
        Some("warn") => log::LevelFilter::Warn,
        Some("error") | Some("fatal") => log::LevelFilter::Error,
        _ => log::LevelFilter::Info,
    };
    let logger = LOGGER.get_or_init(|| SuiteLogger {
        name: node_name.trim_start_matches('/').replace('/', "."),
        level,
        rosout: OnceLock::new(),
    });
    if log::set_logger(logger).is_ok() {
        log::set_max_level(level);
    }
}

/// From now on, log lines go to `/rosout` too.
pub fn attach_rosout(handle: NodeLoggingHandle) {
    if let Some(l) = LOGGER.get() {
        let _ = l.rosout.set(handle);
    }
}
