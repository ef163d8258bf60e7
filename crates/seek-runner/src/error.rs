//! Errors of experiments: configurations, result files, episodes and plots.

use std::fmt;
use std::path::PathBuf;

/// A configuration that cannot be run: the file, the line, the key and its value, and why.
///
/// Displays as `FILE:LINE: KEY = VALUE: MESSAGE`, leaving out the parts that are unknown
/// (a TOML syntax error has no key, a missing key has no value).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ConfigError {
    /// Where the configuration came from (a file name as given, or `<string>`).
    pub origin: String,
    /// 1-based line of the offending key in the document, when it can be found.
    pub line: Option<usize>,
    /// Dotted key (`scenario.start`, `policies.blmpc.alpha`), when the error has one.
    pub key: Option<String>,
    /// The offending value as written in TOML, when there is one.
    pub value: Option<String>,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.origin)?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        write!(f, ": ")?;
        if let Some(key) = &self.key {
            write!(f, "{key}")?;
            if let Some(value) = &self.value {
                write!(f, " = {value}")?;
            }
            write!(f, ": ")?;
        }
        write!(f, "{}", self.message)
    }
}

impl std::error::Error for ConfigError {}

/// Everything that can go wrong in this crate.
///
/// Every message is whole by itself: it names the file and says the cause, which is
/// therefore not also given as the error's `source()` (a chain printer such as anyhow's
/// `{:#}` would print it twice).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// An invalid configuration.
    #[error(transparent)]
    Config(#[from] Box<ConfigError>),
    /// A file could not be read or written.
    #[error("{}: {cause}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The cause.
        cause: std::io::Error,
    },
    /// A result file that does not parse or does not belong to the experiment.
    #[error("{}:{line}: {message}", path.display())]
    Record {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// Results on disk that belong to another experiment, or that disagree.
    #[error("{0}")]
    Mismatch(String),
    /// A request the experiment cannot serve (an unknown policy or scenario, a bad shard).
    #[error("{0}")]
    Usage(String),
    /// An episode that could not go on (a policy that failed to plan, for example).
    #[error("episode {episode} of policy {policy} in scenario {scenario}: {cause}")]
    Episode {
        /// The scenario label.
        scenario: String,
        /// The policy name.
        policy: String,
        /// The episode index.
        episode: u64,
        /// The simulator's error.
        cause: seek_sim::Error,
    },
    /// A figure that could not be drawn.
    #[error("plot: {0}")]
    Plot(String),
    /// JSON that could not be written or read.
    #[error("{}: {cause}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// The cause.
        cause: serde_json::Error,
    },
    /// A run folder that another process is writing to.
    #[error("{} is in use by {holder}: wait for it to finish, or use another --out", dir.display())]
    Busy {
        /// The run folder.
        dir: PathBuf,
        /// Who holds it, as the holder recorded itself.
        holder: String,
    },
}

impl From<ConfigError> for Error {
    fn from(e: ConfigError) -> Self {
        Self::Config(Box::new(e))
    }
}

impl Error {
    /// An I/O error on `path`.
    pub(crate) fn io(path: impl Into<PathBuf>, cause: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            cause,
        }
    }
}

/// Result with this crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;
