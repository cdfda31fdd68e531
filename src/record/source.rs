//! `pushdrag/source`: what a recording needs to be reopened and re-planned (the session file,
//! the frame as read with its transform, the parameters, filter and versions), one blob per
//! part, static (see [`crate::formats::recorded`]).

use super::RecordError;
use crate::formats::recorded::RecordedSource;
use crate::input::recording::SOURCE_ENTITY;
use rerun::RecordingStream;

/// Logs `source`'s parts under [`SOURCE_ENTITY`].
pub fn log_source(rec: &RecordingStream, source: &RecordedSource) -> Result<(), RecordError> {
    let parts = source.to_parts().map_err(RecordError::Source)?;
    let mut values = rerun::AnyValues::default();
    for (name, bytes) in parts {
        values = values.with_component::<rerun::components::Blob>(
            name,
            [rerun::components::Blob::from(bytes)],
        );
    }
    rec.log_static(SOURCE_ENTITY, &values)?;
    Ok(())
}
