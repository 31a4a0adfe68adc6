//! Everything a fast step precomputes from a database, owned in one place: built once when the
//! database is opened and lent to every stream's [`MatchData`].

use super::audio_index::AudioIndex;
use super::data::MatchData;
use super::text_store::CompactText;
use crate::Result;

/// The sliding audio index (when the windows are narrow enough for it) and the compact text.
/// Neither changes a step's choice; both make it faster.
#[derive(Debug, Clone, PartialEq)]
pub struct MatchIndex {
    pub audio: Option<AudioIndex>,
    pub text: CompactText,
}

impl MatchIndex {
    /// One pass over the windows and one over the sentence embeddings.
    pub fn build(data: &MatchData) -> Result<MatchIndex> {
        let p = data.parts();
        Ok(MatchIndex {
            audio: AudioIndex::build(data).ok(),
            text: CompactText::build(p.sentence_embeddings, p.text_dim)?,
        })
    }
}

impl<'a> MatchData<'a> {
    /// The same data with `index` attached, each part checked against the data
    /// ([`with_audio_index`](Self::with_audio_index), [`with_compact_text`](Self::with_compact_text)).
    pub fn with_index(self, index: &'a MatchIndex) -> Result<Self> {
        let data = self.with_compact_text(index.text.parts())?;
        match &index.audio {
            Some(audio) => data.with_audio_index(audio),
            None => Ok(data),
        }
    }
}
