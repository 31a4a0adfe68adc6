//! Everything a fast step precomputes from a database, owned in one place: built once when the
//! database is opened and lent to every stream's [`MatchData`].

use super::audio_index::AudioIndex;
use super::data::MatchData;
use super::text_index::TextIndex;
use super::text_store::CompactText;
use crate::Result;

/// The sliding audio index (when the windows are narrow enough for it), the compact text and
/// the positions with words by code. None changes a step's choice; all make it faster.
#[derive(Debug, Clone, PartialEq)]
pub struct MatchIndex {
    pub audio: Option<AudioIndex>,
    pub text: CompactText,
    pub text_positions: TextIndex,
}

impl MatchIndex {
    /// One pass over the windows and one over the sentence embeddings.
    pub fn build(data: &MatchData) -> Result<MatchIndex> {
        let p = data.parts();
        let text = CompactText::build(p.sentence_embeddings, p.text_dim)?;
        let audio = AudioIndex::build(data)
            .inspect_err(|e| {
                tracing::warn!(
                    "no sliding audio index ({e}): audio windows are compared one by one"
                )
            })
            .ok();
        Ok(MatchIndex {
            audio,
            text_positions: TextIndex::build(data, &text.parts()),
            text,
        })
    }
}

impl<'a> MatchData<'a> {
    /// The same data with `index` attached, each part checked against the data
    /// ([`with_audio_index`](Self::with_audio_index), [`with_compact_text`](Self::with_compact_text)).
    pub fn with_index(self, index: &'a MatchIndex) -> Result<Self> {
        let data = self
            .with_compact_text(index.text.parts())?
            .with_text_index(&index.text_positions)?;
        match &index.audio {
            Some(audio) => data.with_audio_index(audio),
            None => Ok(data),
        }
    }

    /// [`with_index`](Self::with_index) without the checks (one pass over the windows and one
    /// over the sentence embeddings), for an index built from this same data by its owner.
    pub(crate) fn with_own_index(self, index: &'a MatchIndex) -> Self {
        self.attach(index)
    }
}
