//! The interface state machine: FMI versions, interfaces, the modes of both standards' state
//! machines, and the rows of an allowed-state table ([`Call`]). Each FMU writes its own table
//! (one `const` per function); the [`guard`](crate::guard()) checks it.

/// The FMI version an instance was made for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Version {
    Fmi2,
    Fmi3,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interface {
    ModelExchange,
    CoSimulation,
}

impl Interface {
    pub fn name(self) -> &'static str {
        match self {
            Interface::ModelExchange => "Model Exchange",
            Interface::CoSimulation => "Co-Simulation",
        }
    }
}

/// The states of the FMI state machines. FMI 2 Co-Simulation's `stepComplete` is `StepMode`;
/// `stepInProgress`, `stepFailed` and `stepCanceled` never occur (no asynchronous steps, no
/// Discard). `Error` is entered when the model fails or a call panics. A Co-Simulation-only FMU
/// never enters `EventMode` or `ContinuousTimeMode` unless its importer uses Event Mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    Instantiated,
    InitializationMode,
    EventMode,
    ContinuousTimeMode,
    StepMode,
    Terminated,
    Error,
}

impl Mode {
    pub const ALL: [Mode; 7] = [
        Mode::Instantiated,
        Mode::InitializationMode,
        Mode::EventMode,
        Mode::ContinuousTimeMode,
        Mode::StepMode,
        Mode::Terminated,
        Mode::Error,
    ];

    /// The state's name in the version's standard text.
    pub fn name(self, version: Version) -> &'static str {
        match (self, version) {
            (Mode::Instantiated, _) => "Instantiated",
            (Mode::InitializationMode, _) => "Initialization Mode",
            (Mode::EventMode, _) => "Event Mode",
            (Mode::ContinuousTimeMode, _) => "Continuous-Time Mode",
            (Mode::StepMode, Version::Fmi2) => "stepComplete",
            (Mode::StepMode, Version::Fmi3) => "Step Mode",
            (Mode::Terminated, _) => "Terminated",
            (Mode::Error, _) => "Error",
        }
    }

    /// Stable code (serialized FMU states store it).
    pub fn code(self) -> u8 {
        self as u8
    }

    pub fn from_code(code: u8) -> Option<Mode> {
        Mode::ALL.get(usize::from(code)).copied()
    }
}

/// A set of modes (one row of an allowed-state table).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Modes(u8);

impl Modes {
    pub const ANY: Modes = Modes::of(&Mode::ALL);

    pub const fn of(modes: &[Mode]) -> Modes {
        let mut bits = 0u8;
        let mut i = 0;
        while i < modes.len() {
            bits |= 1 << modes[i] as u8;
            i += 1;
        }
        Modes(bits)
    }

    pub fn contains(self, mode: Mode) -> bool {
        self.0 & (1 << mode as u8) != 0
    }

    /// The names of the modes in the version's words, in state-machine order.
    pub fn names(self, version: Version) -> String {
        let names: Vec<_> = Mode::ALL
            .iter()
            .filter(|m| self.contains(**m))
            .map(|m| m.name(version))
            .collect();
        names.join(", ")
    }
}

/// One row of a version's allowed-state table: the function's name, the modes in which it may
/// be called and, for interface-specific functions, the interface.
#[derive(Debug, Clone, Copy)]
pub struct Call {
    pub name: &'static str,
    pub version: Version,
    pub modes: Modes,
    pub only: Option<Interface>,
}

impl Call {
    pub const fn new(name: &'static str, version: Version, modes: Modes) -> Self {
        Self {
            name,
            version,
            modes,
            only: None,
        }
    }

    /// A Model Exchange function.
    pub const fn me(self) -> Self {
        Self {
            only: Some(Interface::ModelExchange),
            ..self
        }
    }

    /// A Co-Simulation function.
    pub const fn cs(self) -> Self {
        Self {
            only: Some(Interface::CoSimulation),
            ..self
        }
    }
}
