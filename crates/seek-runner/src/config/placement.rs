//! Where the source and the robots are, and how the first measurement is taken, as
//! `[scenario]` writes them: a cell `[x, y]` or a word, a list of starts for a team (SPEC
//! sections 10 and 14).

use std::fmt;

use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::{Deserialize, Serialize, Serializer};

/// Where the source is: `[x, y]`, `"uniform"` or `"posterior"` (`scenario.source`).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum SourceParam {
    /// A given cell.
    Cell([usize; 2]),
    /// Uniform over the cells `min_start_distance` allows.
    #[default]
    Uniform,
    /// Drawn from the belief after the first measurement (SPEC section 10).
    Posterior,
    /// The cells of several sources (SPEC section 15), `scenario.sources` of them.
    List(Vec<[usize; 2]>),
}

/// How the belief over several sources is held (`scenario.source_estimator`, SPEC section
/// 15).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SourceEstimatorParam {
    /// Exact where the sets are few enough (`seek_bayes::EXACT_SET_LIMIT`), particles
    /// otherwise.
    #[default]
    Auto,
    /// Every set: refused beyond the limit.
    Exact,
    /// The resample-move particle filter (`scenario.particles`).
    Particles,
}

/// Where the robot starts: `[x, y]`, `"uniform"` or `"center"` (`scenario.start`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StartParam {
    /// A given cell.
    Cell([usize; 2]),
    /// Uniform over the grid (subject to `min_start_distance`).
    #[default]
    Uniform,
    /// The centre cell `(W / 2, H / 2)`.
    Center,
}

/// Where a team's robots start (`scenario.start`, SPEC section 14): one placement for every
/// robot (`[x, y]`, `"uniform"`, `"center"`), or a list of one per robot
/// (`[[85, 15], [15, 85]]`, `["center", [3, 4]]`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum StartsParam {
    /// One placement for every robot (the only form for one robot).
    Every(StartParam),
    /// One placement per robot, in robot order.
    Each(Vec<StartParam>),
}

impl Default for StartsParam {
    fn default() -> Self {
        Self::Every(StartParam::default())
    }
}

/// Whether a team shares one belief (`scenario.team`, SPEC section 14).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TeamParam {
    /// One belief, every robot's measurements fused.
    #[default]
    Shared,
    /// Each robot its own belief: the comparator.
    Independent,
}

/// How the first measurement is obtained (`scenario.initial_measurement`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InitialMeasurementParam {
    /// Drawn from the sensor like every other.
    #[default]
    Sampled,
    /// Conditioned on at least one hit (SPEC section 10).
    Positive,
}

/// A cell `[x, y]` or one of a few words; shared by [`SourceParam`] and [`StartParam`].
enum CellOrWord {
    Cell([usize; 2]),
    Word(String),
}

struct CellOrWordVisitor(&'static str);

impl<'de> Visitor<'de> for CellOrWordVisitor {
    type Value = CellOrWord;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "a cell [x, y] or {}", self.0)
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<CellOrWord, E> {
        Ok(CellOrWord::Word(v.to_owned()))
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<CellOrWord, A::Error> {
        let x = seq
            .next_element::<usize>()?
            .ok_or_else(|| de::Error::invalid_length(0, &self))?;
        let y = seq
            .next_element::<usize>()?
            .ok_or_else(|| de::Error::invalid_length(1, &self))?;
        if seq.next_element::<de::IgnoredAny>()?.is_some() {
            return Err(de::Error::invalid_length(3, &self));
        }
        Ok(CellOrWord::Cell([x, y]))
    }
}

/// An element of a `scenario.source` list: a coordinate (the list is then one cell) or a
/// cell (the list is one per source).
enum SourceElement {
    Coordinate(usize),
    Cell([usize; 2]),
}

impl<'de> Deserialize<'de> for SourceElement {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct ElementVisitor;
        impl<'de> Visitor<'de> for ElementVisitor {
            type Value = SourceElement;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, "a coordinate or a cell [x, y]")
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<SourceElement, E> {
                usize::try_from(v)
                    .map(SourceElement::Coordinate)
                    .map_err(|_| E::invalid_value(de::Unexpected::Unsigned(v), &self))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<SourceElement, E> {
                usize::try_from(v)
                    .map(SourceElement::Coordinate)
                    .map_err(|_| E::invalid_value(de::Unexpected::Signed(v), &self))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<SourceElement, A::Error> {
                match Vec::<usize>::deserialize(de::value::SeqAccessDeserializer::new(seq))?[..] {
                    [x, y] => Ok(SourceElement::Cell([x, y])),
                    ref other => Err(de::Error::invalid_length(other.len(), &"a cell [x, y]")),
                }
            }
        }
        d.deserialize_any(ElementVisitor)
    }
}

impl<'de> Deserialize<'de> for SourceParam {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct SourceVisitor;
        impl<'de> Visitor<'de> for SourceVisitor {
            type Value = SourceParam;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(
                    f,
                    "a cell [x, y], \"uniform\", \"posterior\" or a list of cells, one per source"
                )
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<SourceParam, E> {
                match v {
                    "uniform" => Ok(SourceParam::Uniform),
                    "posterior" => Ok(SourceParam::Posterior),
                    _ => Err(E::invalid_value(de::Unexpected::Str(v), &self)),
                }
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<SourceParam, A::Error> {
                let mut coordinates = Vec::new();
                let mut cells = Vec::new();
                while let Some(e) = seq.next_element::<SourceElement>()? {
                    match e {
                        SourceElement::Coordinate(c) => coordinates.push(c),
                        SourceElement::Cell(c) => cells.push(c),
                    }
                }
                match (coordinates.as_slice(), cells.is_empty()) {
                    (&[x, y], true) => Ok(SourceParam::Cell([x, y])),
                    ([], false) => Ok(SourceParam::List(cells)),
                    _ => Err(de::Error::invalid_value(de::Unexpected::Seq, &self)),
                }
            }
        }
        d.deserialize_any(SourceVisitor)
    }
}

impl<'de> Deserialize<'de> for StartParam {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        const WORDS: &str = "\"uniform\" or \"center\"";
        match d.deserialize_any(CellOrWordVisitor(WORDS))? {
            CellOrWord::Cell(c) => Ok(Self::Cell(c)),
            CellOrWord::Word(w) if w == "uniform" => Ok(Self::Uniform),
            CellOrWord::Word(w) if w == "center" => Ok(Self::Center),
            CellOrWord::Word(w) => Err(de::Error::invalid_value(
                de::Unexpected::Str(&w),
                &CellOrWordVisitor(WORDS),
            )),
        }
    }
}

/// An element of a `scenario.start` list: a coordinate (the list is then one cell) or a
/// placement (the list is one per robot).
enum StartElement {
    Coordinate(usize),
    Start(StartParam),
}

impl<'de> Deserialize<'de> for StartElement {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct ElementVisitor;
        impl<'de> Visitor<'de> for ElementVisitor {
            type Value = StartElement;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, "a coordinate, a cell [x, y], \"uniform\" or \"center\"")
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<StartElement, E> {
                usize::try_from(v)
                    .map(StartElement::Coordinate)
                    .map_err(|_| E::invalid_value(de::Unexpected::Unsigned(v), &self))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<StartElement, E> {
                usize::try_from(v)
                    .map(StartElement::Coordinate)
                    .map_err(|_| E::invalid_value(de::Unexpected::Signed(v), &self))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<StartElement, E> {
                StartParam::deserialize(de::value::StrDeserializer::<E>::new(v))
                    .map(StartElement::Start)
            }
            fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<StartElement, A::Error> {
                StartParam::deserialize(de::value::SeqAccessDeserializer::new(seq))
                    .map(StartElement::Start)
            }
        }
        d.deserialize_any(ElementVisitor)
    }
}

impl<'de> Deserialize<'de> for StartsParam {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct StartsVisitor;
        impl<'de> Visitor<'de> for StartsVisitor {
            type Value = StartsParam;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(
                    f,
                    "a cell [x, y], \"uniform\", \"center\" or a list of them, one per robot"
                )
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<StartsParam, E> {
                StartParam::deserialize(de::value::StrDeserializer::<E>::new(v))
                    .map(StartsParam::Every)
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<StartsParam, A::Error> {
                let mut coordinates = Vec::new();
                let mut starts = Vec::new();
                while let Some(e) = seq.next_element::<StartElement>()? {
                    match e {
                        StartElement::Coordinate(c) => coordinates.push(c),
                        StartElement::Start(s) => starts.push(s),
                    }
                }
                match (coordinates.as_slice(), starts.is_empty()) {
                    (&[x, y], true) => Ok(StartsParam::Every(StartParam::Cell([x, y]))),
                    ([], false) => Ok(StartsParam::Each(starts)),
                    _ => Err(de::Error::invalid_value(de::Unexpected::Seq, &self)),
                }
            }
        }
        d.deserialize_any(StartsVisitor)
    }
}

impl Serialize for StartsParam {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Self::Every(one) => one.serialize(s),
            Self::Each(list) => list.serialize(s),
        }
    }
}

impl Serialize for SourceParam {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Self::Cell(c) => c.serialize(s),
            Self::Uniform => s.serialize_str("uniform"),
            Self::Posterior => s.serialize_str("posterior"),
            Self::List(cells) => cells.serialize(s),
        }
    }
}

impl Serialize for StartParam {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Self::Cell(c) => c.serialize(s),
            Self::Uniform => s.serialize_str("uniform"),
            Self::Center => s.serialize_str("center"),
        }
    }
}
