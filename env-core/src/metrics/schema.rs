//! What a metric and a cost term of the episode record are, and the macro `episode_record!`
//! that derives the record's types, tables and cost from the one table of [`super::record`].

/// What a metric is, for its summary column: the Rust type of its [`EngagementMetrics`](super::EngagementMetrics) field.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MetricKind {
    /// A yes/no outcome (`bool`; a boolean summary column).
    Flag,
    /// A number every episode has (`f64`).
    Value,
    /// A number some episodes lack (`Option<f64>`; NaN in the summary columns, an absent key
    /// in the Python infos).
    Optional,
    /// A count (`u32`; a float summary column).
    Count,
}

impl MetricKind {
    /// The kind's name, as the Python front reads it (`flag`, `value`, `optional`, `count`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Flag => "flag",
            Self::Value => "value",
            Self::Optional => "optional",
            Self::Count => "count",
        }
    }
}

/// The field types of [`EngagementMetrics`](super::EngagementMetrics) and how each reads as a number.
pub trait MetricValue: Copy {
    /// The kind of a field of this type.
    const KIND: MetricKind;
    /// The value as a number (`None`: the episode has none).
    fn number(self) -> Option<f64>;
}

impl MetricValue for bool {
    const KIND: MetricKind = MetricKind::Flag;
    fn number(self) -> Option<f64> {
        Some(f64::from(u8::from(self)))
    }
}

impl MetricValue for f64 {
    const KIND: MetricKind = MetricKind::Value;
    fn number(self) -> Option<f64> {
        Some(self)
    }
}

impl MetricValue for Option<f64> {
    const KIND: MetricKind = MetricKind::Optional;
    fn number(self) -> Option<f64> {
        self
    }
}

impl MetricValue for u32 {
    const KIND: MetricKind = MetricKind::Count;
    fn number(self) -> Option<f64> {
        Some(f64::from(self))
    }
}

/// How the evaluation report (`clutch-sim compare`) shows a metric.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shown {
    /// Not a row of the report.
    Hidden,
    /// In its SI unit.
    Si,
    /// Divided by `scale`, in `unit` (e.g. `kJ`, 1000).
    In(&'static str, f64),
}

/// One metric of the episode record: a field of [`EngagementMetrics`](super::EngagementMetrics) and a summary column.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Metric {
    /// Field and summary-column name.
    pub name: &'static str,
    /// SI unit (empty for a flag or a count).
    pub unit: &'static str,
    /// What it is, in words (the report's row label before its unit).
    pub label: &'static str,
    /// Its type.
    pub kind: MetricKind,
    /// Its row of the evaluation report.
    pub shown: Shown,
}

impl Metric {
    /// The report's unit and divisor (`None`: not in the report).
    pub fn report_unit(&self) -> Option<(&'static str, f64)> {
        match self.shown {
            Shown::Hidden => None,
            Shown::Si => Some((self.unit, 1.0)),
            Shown::In(unit, scale) => Some((unit, scale)),
        }
    }
}

/// One term of the engagement cost: a weight of [`CostWeights`](super::CostWeights) and a field of
/// [`EngagementCost`](super::EngagementCost) (summary column `cost_<name>`). The term is `weight · measure / scale`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CostTerm {
    /// Weight, term and column (`cost_<name>`) name.
    pub name: &'static str,
    /// Unit of the scale (empty: the measure is dimensionless).
    pub unit: &'static str,
    /// The measure's scale.
    pub scale: f64,
    /// Default weight (the benchmark's cost).
    pub weight: f64,
    /// The term as the docs write it, after `<name>·` (e.g. `t_slip / 0.5 s`).
    pub formula: &'static str,
    /// What it charges, in words.
    pub label: &'static str,
}

/// `a + b + c + …` of the named fields of `$c`, in the order given (left to right).
macro_rules! sum_fields {
    ($c:ident; $first:ident $(, $rest:ident)*) => { $c.$first $(+ $c.$rest)* };
}

/// The episode record: the metrics (name, type, SI unit, label, report row) and the cost
/// terms (name, default weight, scale with its unit, docs formula, label, measure). From it
/// derive [`EngagementMetrics`], [`CostWeights`], [`EngagementCost`], [`METRICS`],
/// [`COST_TERMS`] (the summary columns of every front and the docs text) and the cost.
macro_rules! episode_record {
    (
        metrics {
            $( $(#[$mattr:meta])* $m:ident: $mty:ty, $munit:literal, $mlabel:literal, $shown:expr; )*
        }
        costs {
            $( $(#[$cattr:meta])* $c:ident = $w:literal, per $scale:expr, $cunit:literal,
               $formula:literal, $clabel:literal, |$mp:pat_param, $fp:pat_param| $measure:expr; )*
        }
    ) => {
        /// Metrics of one episode (rows of [`METRICS`], in its order).
        #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
        pub struct EngagementMetrics {
            $( $(#[$mattr])* pub $m: $mty, )*
        }

        /// The metrics of the episode record, in field and summary-column order.
        pub const METRICS: &[Metric] = &[
            $( Metric {
                name: stringify!($m),
                unit: $munit,
                label: $mlabel,
                kind: <$mty as MetricValue>::KIND,
                shown: $shown,
            }, )*
        ];
        /// Number of metrics.
        pub const METRIC_COUNT: usize = [$(stringify!($m)),*].len();

        impl EngagementMetrics {
            /// Every metric as a number, in [`METRICS`] order (`None`: the episode has none; a
            /// flag is 0 or 1).
            pub fn numbers(&self) -> [Option<f64>; METRIC_COUNT] {
                [$( MetricValue::number(self.$m), )*]
            }
        }

        /// Weights of the engagement cost `J` (module docs); the defaults are the benchmark's
        /// cost, the one every summary reports. All are dimensionless (the scales are those of
        /// [`COST_TERMS`]).
        #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
        #[serde(default, deny_unknown_fields)]
        pub struct CostWeights {
            $( $(#[$cattr])* pub $c: f64, )*
        }

        impl Default for CostWeights {
            fn default() -> Self {
                Self { $( $c: $w, )* }
            }
        }

        /// The engagement cost of an episode, term by term (each already weighted).
        #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
        pub struct EngagementCost {
            /// The sum of the terms.
            pub total: f64,
            $( #[doc = concat!("Weighted ", $clabel, ".")] pub $c: f64, )*
        }

        /// The terms of the engagement cost, in field and summary-column order.
        pub const COST_TERMS: &[CostTerm] = &[
            $( CostTerm {
                name: stringify!($c),
                unit: $cunit,
                scale: $scale,
                weight: $w,
                formula: $formula,
                label: $clabel,
            }, )*
        ];
        /// Number of cost terms.
        pub const COST_TERM_COUNT: usize = [$(stringify!($c)),*].len();

        impl EngagementCost {
            /// The weighted terms in [`COST_TERMS`] order (without the total).
            pub fn terms(&self) -> [f64; COST_TERM_COUNT] {
                [$( self.$c, )*]
            }
        }

        impl CostWeights {
            /// The weights with their field names.
            pub fn named(&self) -> [(&'static str, f64); COST_TERM_COUNT] {
                [$( (stringify!($c), self.$c), )*]
            }

            /// The cost of an episode with metrics `m`; `failed` adds the failure charge. Also
            /// the running cost of an episode in progress (`failed = false`, `m` from
            /// [`MetricsAccumulator::finish`](super::accumulator::MetricsAccumulator::finish)): its increments are the default reward.
            pub fn cost(&self, m: &EngagementMetrics, failed: bool) -> EngagementCost {
                let mut c = EngagementCost {
                    total: 0.0,
                    $( $c: {
                        let ($mp, $fp): (&EngagementMetrics, bool) = (m, failed);
                        self.$c * $measure / $scale
                    }, )*
                };
                // Summed in a fixed order (part of the bit-for-bit reproducibility of rewards).
                c.total = $crate::metrics::schema::sum_fields!(c; $($c),*);
                c
            }
        }
    };
}

pub(crate) use {episode_record, sum_fields};
