//! The chunk list: what [`super::TraceWriter`] records in its MCAP files
//! beside the standard indexes, and [`super::McapTrace`] trusts once it has
//! checked it against them. Both sides depend on this module, not on each
//! other.

/// The topic of the trace channel when none is given.
pub const DEFAULT_TOPIC: &str = "/srtr/trace";

/// The name of the metadata record in which [`super::TraceWriter`] lists its
/// chunks: keys `topic`, and `chunks`, a JSON array with one
/// `[first t, last t, messages, least log time, greatest log time]` per
/// chunk of the channel, in file order.
pub(crate) const CHUNKS_METADATA: &str = "srtr.trace_chunks";

/// One chunk as the chunk list records it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct ChunkEntry {
    pub(crate) first_t: u64,
    pub(crate) last_t: u64,
    pub(crate) messages: u64,
    /// The least and the greatest log time, as the chunk's index has them.
    pub(crate) start_time: u64,
    pub(crate) end_time: u64,
}

impl ChunkEntry {
    /// The entry as the chunk list stores it: five numbers.
    pub(crate) fn to_array(self) -> [u64; 5] {
        [
            self.first_t,
            self.last_t,
            self.messages,
            self.start_time,
            self.end_time,
        ]
    }

    pub(crate) fn from_array([first_t, last_t, messages, start_time, end_time]: [u64; 5]) -> Self {
        ChunkEntry {
            first_t,
            last_t,
            messages,
            start_time,
            end_time,
        }
    }
}
