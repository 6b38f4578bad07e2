//! Material maps as OpenEXR: 32-bit float channels (R, G, B, or Y for one), ZIP-compressed
//! scan lines, the scene in a text attribute as a PNG map carries it.

use crate::scene_file::{metadata_json, ShotMetadata, PNG_KEY};
use exr::prelude::*;

/// `values` (`channels` floats a texel, row-major, row 0 the top) of a `side` x `side` map as
/// an EXR file.
pub fn encode(
    meta: &ShotMetadata,
    name: &str,
    channels: usize,
    values: &[f32],
) -> std::result::Result<Vec<u8>, exr::error::Error> {
    let size = (meta.width as usize, meta.height as usize);
    let names: &[&str] = if channels == 1 {
        &["Y"]
    } else {
        &["R", "G", "B"]
    };
    let list = names
        .iter()
        .enumerate()
        .map(|(c, n)| {
            let samples = values.iter().skip(c).step_by(channels).copied().collect();
            AnyChannel::new(*n, FlatSamples::F32(samples))
        })
        .collect();
    let mut attributes = LayerAttributes::named(name);
    attributes.software_name = Some(Text::from(
        format!("punos {}", env!("CARGO_PKG_VERSION")).as_str(),
    ));
    attributes.other.insert(
        Text::from(PNG_KEY),
        AttributeValue::Text(Text::from(ascii_json(&metadata_json(meta)).as_str())),
    );
    let layer = Layer::new(
        size,
        attributes,
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(list),
    );
    let mut out = std::io::Cursor::new(Vec::new());
    Image::from_layer(layer).write().to_buffered(&mut out)?;
    Ok(out.into_inner())
}

/// JSON text with every character past ASCII escaped (`\uXXXX`, surrogate pairs past the
/// first plane): the same JSON, in the bytes an EXR text attribute holds.
fn ascii_json(json: &str) -> String {
    let mut out = String::with_capacity(json.len());
    for c in json.chars() {
        if c.is_ascii() {
            out.push(c);
        } else {
            let mut units = [0u16; 2];
            for unit in c.encode_utf16(&mut units) {
                out.push_str(&format!("\\u{unit:04x}"));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn json_past_ascii_is_escaped_and_reads_the_same() {
        let json = serde_json::to_string(&"kori/ä/🧺").unwrap();
        let ascii = super::ascii_json(&json);
        assert!(ascii.is_ascii(), "{ascii}");
        assert_eq!(serde_json::from_str::<String>(&ascii).unwrap(), "kori/ä/🧺");
    }
}
