//! A channel's decode plan ([`crate::ingest::mcap::decode::slots`]): compiled once from its schema and the fields its
//! mapping reads; a message it cannot decode goes through the tree decoder instead.

use super::channel::ChanState;
use crate::ingest::mcap::decode::cdr::plan::CdrPlan;
use crate::ingest::mcap::decode::protobuf::plan::ProtoPlan;
use crate::ingest::mcap::decode::slots::{Rows, Want};
use crate::ingest::mcap::decode::{Decoder, protobuf::Reading};
use crate::ingest::mcap::foreign::slots::{AuxSlots, PlanSlots};
use crate::ingest::mcap::foreign::{AuxSeries, Role};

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

/// The decode plan of one channel, with its reused buffers.
pub(crate) struct Planned {
    dec: PlanDec,
    pub(crate) rows: Rows,
    /// In the order of the channel's roles.
    pub(crate) roles: Vec<RoleSlots>,
}

impl Planned {
    /// The plan of a channel with these roles, `None` when its fields need the tree decoder (JSON, or paths a
    /// plan does not cover).
    pub(crate) fn new(
        decoder: &Decoder,
        cdr: Option<&crate::ingest::mcap::decode::cdr::Plan>,
        proto: Option<&Reading>,
        roles: &[Role],
        states: &[ChanState<'_>; 3],
        aux: &[AuxSeries],
    ) -> Option<Self> {
        let mut want = Want::default();
        let roles: Vec<RoleSlots> = roles
            .iter()
            .map(|r| match r {
                Role::Primary(k) => RoleSlots::Primary(PlanSlots::new(&states[*k].plan, &mut want)),
                Role::Aux(a) => RoleSlots::Aux(AuxSlots::new(&aux[*a], &mut want)),
            })
            .collect();
        let dec = match (decoder, cdr, proto) {
            (Decoder::Cdr(set), Some(plan), _) => PlanDec::Cdr(CdrPlan::new(set, plan, &want)?),
            (Decoder::Protobuf(_), _, Some(Reading::Wire(plan))) => PlanDec::Proto(ProtoPlan::new(plan, &want)?),
            _ => return None,
        };
        Some(Self { dec, rows: Rows::default(), roles })
    }

    /// Decodes one message into [`Self::rows`]; an `Err` sends it to the tree decoder.
    pub(crate) fn decode(&mut self, decoder: &Decoder, data: &[u8]) -> Result<(), String> {
        match (&self.dec, decoder) {
            (PlanDec::Cdr(p), Decoder::Cdr(set)) => p.decode(set, data, &mut self.rows),
            (PlanDec::Proto(p), _) => p.decode(data, &mut self.rows),
            _ => Err("decoder and plan differ".into()),
        }
    }
}
