//! The test-only driver of the reference decoders: the same read of an MCAP file as the product's
//! ([`super::read`]: container, records, channels, flat JSON, limits), with the messages of mapped channels
//! decoded by one of the references the product's [`super::Plans`] is tested against (`foreign/plan_tests.rs`,
//! `foreign/file_tests.rs`). None of this is compiled into the product.

use super::{Channels, Decoding, Sub};
use crate::ingest::channels::Channel;
use crate::ingest::error::IngestError;
use crate::ingest::limits::IngestLimits;
use crate::ingest::mapping::Mapping;
use crate::ingest::mcap::foreign::Role;
use crate::ingest::mcap::planned::RoleSlots;
use crate::ingest::trip::Trip;
use std::cell::Cell;
use std::path::Path;

/// How the messages of channels read through a mapping are decoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum DecodePath {
    /// The product's [`super::Plans`]: decode plans writing straight into the columns (a message a plan cannot decode
    /// goes through the tree).
    Plans,
    /// Decode plans, each message through a row of cells first (the way before the direct push).
    PlansThroughCells,
    /// Every message through the tree decoders, no plans (their trees read into slots, as the product does for
    /// a message without a plan).
    Tree,
    /// Every message through the tree decoders, read by the mapping's tree reader (`foreign/tree_reader.rs`):
    /// the reference of the slot reader.
    TreeReference,
}

/// A [`DecodePath`], counting the messages a plan decoded.
struct Reference {
    how: DecodePath,
    planned: Cell<usize>,
}

impl Decoding for Reference {
    fn message(&self, out: &mut Channels<'_>, sub: &mut Sub, lt: u64, data: &[u8]) -> Result<(), IngestError> {
        match self.how {
            DecodePath::Plans => {
                let planned = out.decode_into_slots(sub, data)?;
                self.planned.set(self.planned.get() + usize::from(planned));
                out.push_slots(sub, lt)
            }
            DecodePath::PlansThroughCells => {
                let planned = out.decode_into_slots(sub, data)?;
                self.planned.set(self.planned.get() + usize::from(planned));
                for (r, slots) in sub.roles.iter().zip(&sub.reads.roles) {
                    match (r, slots) {
                        (Role::Primary(k), RoleSlots::Primary(s)) => {
                            out.states[*k].slot_message_by_cells(s, &sub.reads.rows, lt, &sub.topic)?;
                        }
                        (Role::Aux(a), RoleSlots::Aux(s)) => {
                            let ch = Channel::ALL[out.aux[*a].k].name();
                            let pushed = out.aux[*a].push_slots(s, &sub.reads.rows, lt);
                            pushed.map_err(|m| sub.topic.error(&out.file, ch, m))?;
                        }
                        _ => {}
                    }
                }
                Ok(())
            }
            DecodePath::Tree => {
                let value = out.tree(sub, data)?;
                sub.reads.rows.fill_from_tree(&sub.reads.want, &value);
                out.push_slots(sub, lt)
            }
            DecodePath::TreeReference => {
                let value = out.tree(sub, data)?;
                for r in &sub.roles {
                    match r {
                        Role::Primary(k) => out.states[*k].tree_message(&value, lt, &sub.topic)?,
                        Role::Aux(a) => {
                            let ch = Channel::ALL[out.aux[*a].k].name();
                            let pushed = out.aux[*a].push(&value, lt);
                            pushed.map_err(|m| sub.topic.error(&out.file, ch, m))?;
                        }
                    }
                }
                Ok(())
            }
        }
    }
}

/// [`super::read_trip`] with the mapped channels decoded by `how`, and the number of messages a plan decoded
/// (also when the read fails).
pub(crate) fn read_trip_by(
    path: &Path,
    mapping: Option<&Mapping>,
    how: DecodePath,
) -> (Result<Trip, IngestError>, usize) {
    let d = Reference { how, planned: Cell::new(0) };
    let trip = super::read(path, mapping, &IngestLimits::default(), &d);
    (trip, d.planned.get())
}
