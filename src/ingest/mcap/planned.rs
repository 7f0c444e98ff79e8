//! A channel's decode plan ([`crate::ingest::mcap::decode::slots`]): compiled once from its schema and the fields its
//! mapping reads; a message it cannot decode goes through the tree decoder instead, and its tree is read into the
//! same slots. [`Reads`]: those slots, read by the one mapping reader of `foreign/slots.rs`.

use crate::ingest::mcap::decode::cdr::plan::CdrPlan;
use crate::ingest::mcap::decode::protobuf::plan::ProtoPlan;
use crate::ingest::mcap::decode::slots::{Rows, Want};
use crate::ingest::mcap::decode::{Decoder, protobuf::Reading};
use crate::ingest::mcap::foreign::slots::{AuxSlots, PlanSlots};
use crate::ingest::mcap::foreign::{AuxSeries, Plan, Role};

/// How the planned messages are decoded.
enum PlanDec {
    Cdr(CdrPlan),
    Proto(ProtoPlan),
}

/// What one role of the channel reads from the slots.
pub(crate) enum RoleSlots {
    Primary(PlanSlots),
    Aux(AuxSlots),
}

/// What a channel's mapping reads, as slots: the paths of all its roles, and the row of slots each message is
/// decoded into — by its plan, or from its decoded tree ([`Rows::fill_from_tree`]).
pub(crate) struct Reads {
    pub(crate) want: Want,
    pub(crate) rows: Rows,
    /// In the order of the channel's roles.
    pub(crate) roles: Vec<RoleSlots>,
}

impl Reads {
    /// The slots of a channel with these roles (`plans`: those of the canonical channels, [`Role::Primary`]).
    pub(crate) fn new(roles: &[Role], plans: &[&Plan; 3], aux: &[AuxSeries]) -> Self {
        let mut want = Want::default();
        let roles: Vec<RoleSlots> = roles
            .iter()
            .map(|r| match r {
                Role::Primary(k) => RoleSlots::Primary(PlanSlots::new(plans[*k], &mut want)),
                Role::Aux(a) => RoleSlots::Aux(AuxSlots::new(&aux[*a], &mut want)),
            })
            .collect();
        Self { want, rows: Rows::default(), roles }
    }
}

/// The decode plan of one channel.
pub(crate) struct Planned {
    dec: PlanDec,
}

impl Planned {
    /// The plan of a channel reading `want`, `None` when its fields need the tree decoder (JSON, or paths a plan
    /// does not cover).
    pub(crate) fn new(
        decoder: &Decoder,
        cdr: Option<&crate::ingest::mcap::decode::cdr::Plan>,
        proto: Option<&Reading>,
        want: &Want,
    ) -> Option<Self> {
        let dec = match (decoder, cdr, proto) {
            (Decoder::Cdr(set), Some(plan), _) => PlanDec::Cdr(CdrPlan::new(set, plan, want)?),
            (Decoder::Protobuf(_), _, Some(Reading::Wire(plan))) => PlanDec::Proto(ProtoPlan::new(plan, want)?),
            _ => return None,
        };
        Some(Self { dec })
    }

    /// Decodes one message into `rows`; an `Err` sends it to the tree decoder.
    pub(crate) fn decode(&self, decoder: &Decoder, data: &[u8], rows: &mut Rows) -> Result<(), String> {
        match (&self.dec, decoder) {
            (PlanDec::Cdr(p), Decoder::Cdr(set)) => p.decode(set, data, rows),
            (PlanDec::Proto(p), _) => p.decode(data, rows),
            _ => Err("decoder and plan differ".into()),
        }
    }
}
