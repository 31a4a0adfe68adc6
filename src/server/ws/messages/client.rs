//! What a client sends: `StreamConfig`, `WordEvent` and `EndOfStream` as JSON, read into the
//! gRPC messages.

use crate::server::proto as pb;
use crate::{Error, Result};
use serde::de::Error as _;
use serde::{Deserialize, Deserializer};
use serde_json::Value;

/// An enum by its proto name (`"PCM_S16LE"`) or number.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub enum EnumValue {
    Number(i32),
    Name(String),
}

impl EnumValue {
    fn number(&self, what: &str, from_name: fn(&str) -> Option<i32>) -> Result<i32> {
        match self {
            EnumValue::Number(n) => Ok(*n),
            EnumValue::Name(s) => from_name(s)
                .ok_or_else(|| Error::invalid(format!("unknown {what} {}", crate::error::echo(s)))),
        }
    }
}

pub fn encoding(v: &Option<EnumValue>) -> Result<i32> {
    v.as_ref().map_or(Ok(0), |v| {
        v.number("encoding (PCM_S16LE or PCM_F32LE)", |s| {
            pb::AudioEncoding::from_str_name(s).map(|e| e as i32)
        })
    })
}

pub fn frame_format(v: &Option<EnumValue>) -> Result<i32> {
    v.as_ref().map_or(Ok(0), |v| {
        v.number(
            "frame format (FRAME_FORMAT_NONE, FRAME_FORMAT_QUATERNIONS or FRAME_FORMAT_MATRICES)",
            |s| pb::FrameFormat::from_str_name(s).map(|e| e as i32),
        )
    })
}

/// A uint64 from a JSON number or a decimal string (proto3 JSON writes the string).
pub fn uint64<'de, D: Deserializer<'de>>(d: D) -> std::result::Result<u64, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum U64 {
        Number(u64),
        Text(String),
    }
    match U64::deserialize(d) {
        Ok(U64::Number(n)) => Ok(n),
        Ok(U64::Text(s)) => s
            .trim()
            .parse()
            .map_err(|_| D::Error::custom(format!("{} is not a uint64", crate::error::echo(&s)))),
        Err(_) => Err(D::Error::custom(
            "expected a uint64 as a number or a decimal string",
        )),
    }
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(rename_all = "camelCase", deny_unknown_fields, default)]
pub struct AblationJson {
    pub no_audio: bool,
    pub no_text: bool,
    pub no_phase: bool,
    pub audio_cosine: bool,
    pub mismatched: bool,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(rename_all = "camelCase", deny_unknown_fields, default)]
pub struct HeightJson {
    pub joint: String,
    pub height: f64,
    pub above: bool,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(rename_all = "camelCase", deny_unknown_fields, default)]
pub struct ControlsJson {
    pub allowed_codes: Vec<u32>,
    pub forbidden_codes: Vec<u32>,
    pub heights: Vec<HeightJson>,
    pub pose_weight: Option<f32>,
    pub audio_weight: Option<f32>,
    pub text_weight: Option<f32>,
    pub frequency_weight: Option<f32>,
    pub candidate_rank: u32,
    pub first_code_most_frequent: bool,
    pub ties_to_lowest_id: bool,
    pub ablation: Option<AblationJson>,
}

impl From<ControlsJson> for pb::Controls {
    fn from(c: ControlsJson) -> pb::Controls {
        pb::Controls {
            allowed_codes: c.allowed_codes,
            forbidden_codes: c.forbidden_codes,
            heights: c
                .heights
                .into_iter()
                .map(|h| pb::HeightConstraint {
                    joint: h.joint,
                    height: h.height,
                    above: h.above,
                })
                .collect(),
            pose_weight: c.pose_weight,
            audio_weight: c.audio_weight,
            text_weight: c.text_weight,
            frequency_weight: c.frequency_weight,
            candidate_rank: c.candidate_rank,
            first_code_most_frequent: c.first_code_most_frequent,
            ties_to_lowest_id: c.ties_to_lowest_id,
            ablation: c.ablation.map(|a| pb::Ablation {
                no_audio: a.no_audio,
                no_text: a.no_text,
                no_phase: a.no_phase,
                audio_cosine: a.audio_cosine,
                mismatched: a.mismatched,
            }),
        }
    }
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(rename_all = "camelCase", deny_unknown_fields, default)]
pub struct LatencyJson {
    pub word_wait_ms: Option<u32>,
    pub lookahead_codes: Option<u32>,
}

/// `{"type":"config", ...}`: a `StreamConfig`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(rename_all = "camelCase", deny_unknown_fields, default)]
pub struct StreamConfigJson {
    pub database: String,
    pub sample_rate: u32,
    pub encoding: Option<EnumValue>,
    pub channels: u32,
    pub frame_format: Option<EnumValue>,
    #[serde(deserialize_with = "uint64")]
    pub seed: u64,
    pub controls: Option<ControlsJson>,
    pub latency: Option<LatencyJson>,
    pub without_words: bool,
    pub target: String,
}

impl StreamConfigJson {
    fn into_pb(self) -> Result<pb::StreamConfig> {
        Ok(pb::StreamConfig {
            encoding: encoding(&self.encoding)?,
            frame_format: frame_format(&self.frame_format)?,
            database: self.database,
            sample_rate: self.sample_rate,
            channels: self.channels,
            seed: self.seed,
            controls: self.controls.map(Into::into),
            latency: self.latency.map(|l| pb::LatencySettings {
                word_wait_ms: l.word_wait_ms,
                lookahead_codes: l.lookahead_codes,
            }),
            without_words: self.without_words,
            target: self.target,
        })
    }
}

/// `{"type":"word","text":..,"start":..,"end":..}`: a `WordEvent`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WordJson {
    pub text: String,
    pub start: f64,
    pub end: f64,
}

impl From<WordJson> for pb::WordEvent {
    fn from(w: WordJson) -> pb::WordEvent {
        pb::WordEvent {
            text: w.text,
            start: w.start,
            end: w.end,
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct EndJson {}

/// A client's text frame as the gRPC request it stands for.
pub fn client_text(text: &str) -> Result<pb::StreamRequest> {
    use pb::stream_request::Event;
    let value: Value = serde_json::from_str(text)
        .map_err(|e| Error::invalid(format!("a text frame that is not JSON: {e}")))?;
    let Value::Object(mut fields) = value else {
        return Err(Error::invalid(
            "a text frame must be a JSON object with a \"type\"",
        ));
    };
    let kind = match fields.remove("type") {
        Some(Value::String(s)) => s,
        _ => {
            return Err(Error::invalid(
                "a text frame without a string \"type\" (config, word or end)",
            ))
        }
    };
    let rest = Value::Object(fields);
    let bad = |e: serde_json::Error| Error::invalid(format!("a bad {kind} message: {e}"));
    let event = match kind.as_str() {
        "config" => Event::Config(
            serde_json::from_value::<StreamConfigJson>(rest)
                .map_err(bad)?
                .into_pb()?,
        ),
        "word" => Event::Word(
            serde_json::from_value::<WordJson>(rest)
                .map_err(bad)?
                .into(),
        ),
        "end" => {
            serde_json::from_value::<EndJson>(rest).map_err(bad)?;
            Event::End(pb::EndOfStream {})
        }
        other => {
            return Err(Error::invalid(format!(
                "unknown message type {}: a client sends config, word or end",
                crate::error::echo(other)
            )))
        }
    };
    Ok(pb::StreamRequest { event: Some(event) })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_config_in_proto3_json_naming_becomes_the_grpc_config() {
        let r = client_text(
            r#"{"type":"config","sampleRate":16000,"encoding":"PCM_F32LE","seed":"7",
                "frameFormat":"FRAME_FORMAT_MATRICES","controls":{"poseWeight":2,
                "ablation":{"noText":true}},"latency":{"wordWaitMs":100}}"#,
        )
        .map_err(|e| e.to_string());
        let Ok(pb::StreamRequest {
            event: Some(pb::stream_request::Event::Config(c)),
        }) = r
        else {
            panic!("{r:?}")
        };
        assert_eq!(c.sample_rate, 16_000);
        assert_eq!(c.encoding, pb::AudioEncoding::PcmF32le as i32);
        assert_eq!(c.frame_format, pb::FrameFormat::Matrices as i32);
        assert_eq!(c.seed, 7);
        let controls = c.controls.unwrap_or_default();
        assert_eq!(controls.pose_weight, Some(2.0));
        assert!(controls.ablation.unwrap_or_default().no_text);
        assert_eq!(c.latency.unwrap_or_default().word_wait_ms, Some(100));
        assert_eq!(c.target, "");
        let r = client_text(r#"{"type":"config","sampleRate":16000,"target":"vrm"}"#);
        let Ok(pb::StreamRequest {
            event: Some(pb::stream_request::Event::Config(c)),
        }) = r
        else {
            panic!("{r:?}")
        };
        assert_eq!(c.target, "vrm");
    }

    #[test]
    fn bad_text_frames_are_refused_clearly() {
        for (text, says) in [
            ("hello", "not JSON"),
            ("[1]", "JSON object"),
            (r#"{"text":"a"}"#, "\"type\""),
            (r#"{"type":"audio"}"#, "unknown message type"),
            (r#"{"type":"config","sample_rate":16000}"#, "unknown field"),
            (r#"{"type":"config","encoding":"MP3"}"#, "unknown encoding"),
            (r#"{"type":"config","seed":"x"}"#, "uint64"),
            (r#"{"type":"word","text":"a","start":0}"#, "end"),
            (r#"{"type":"end","now":true}"#, "unknown field"),
        ] {
            match client_text(text) {
                Err(e) => {
                    assert_eq!(e.kind(), crate::ErrorKind::InvalidInput);
                    assert!(e.to_string().contains(says), "{text}: {e}");
                }
                Ok(r) => panic!("{text} was taken: {r:?}"),
            }
        }
    }
}
