//! The URIs of glTF buffers and images: `data:` URIs (base64 or percent-encoded) and file
//! paths relative to the glTF file (percent-escapes decoded). Other schemes are refused.

use std::borrow::Cow;
use std::path::Path;

use base64::Engine;
use base64::alphabet;
use base64::engine::{DecodePaddingMode, GeneralPurpose, GeneralPurposeConfig};
use percent_encoding::percent_decode_str;

/// Padding is optional in data URIs, and encoders differ in the bits after the last byte.
const LENIENT: GeneralPurposeConfig = GeneralPurposeConfig::new()
    .with_decode_padding_mode(DecodePaddingMode::Indifferent)
    .with_decode_allow_trailing_bits(true);
const STANDARD: GeneralPurpose = GeneralPurpose::new(&alphabet::STANDARD, LENIENT);
const URL_SAFE: GeneralPurpose = GeneralPurpose::new(&alphabet::URL_SAFE, LENIENT);

/// A URI for messages: data URIs are cut short.
pub(super) fn short(uri: &str) -> String {
    if uri.starts_with("data:") {
        let head: String = uri.chars().take(40).collect();
        format!("{head}...")
    } else {
        uri.to_string()
    }
}

/// The bytes a glTF URI names: a data URI or a file relative to `dir`.
pub(super) fn read_uri(uri: &str, dir: &Path) -> std::result::Result<Vec<u8>, String> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let Some((meta, data)) = rest.split_once(',') else {
            return Err("a data URI without a comma".into());
        };
        return if meta.ends_with(";base64") {
            base64_decode(data).ok_or_else(|| "the data URI is not valid base64".into())
        } else {
            Ok(percent_decode_str(data).collect())
        };
    }
    if let Some((scheme, _)) = uri.split_once("://") {
        return Err(format!(
            "only data URIs and relative file paths can be read, not {scheme}:// URIs"
        ));
    }
    let name = percent_decode_str(uri).decode_utf8_lossy();
    let file = dir.join(name.as_ref());
    crate::files::read_input_file(&file).map_err(|e| format!("cannot read {}: {e}", file.display()))
}

/// Base64, standard or URL-safe, padding optional; whitespace (a data URI wrapped over
/// lines) is skipped.
pub fn base64_decode(s: &str) -> Option<Vec<u8>> {
    let space = |c: char| matches!(c, ' ' | '\n' | '\r' | '\t');
    let compact: Cow<str> = if s.contains(space) {
        s.chars().filter(|&c| !space(c)).collect::<String>().into()
    } else {
        s.into()
    };
    let engine = if compact.contains(['-', '_']) {
        &URL_SAFE
    } else {
        &STANDARD
    };
    engine.decode(compact.as_bytes()).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_and_percent_escapes() {
        assert_eq!(base64_decode("aGVsbG8=").unwrap(), b"hello");
        assert_eq!(base64_decode("aGVsbG8").unwrap(), b"hello");
        assert_eq!(base64_decode("aGVs\nbG8=").unwrap(), b"hello");
        assert_eq!(base64_decode("AAECAw==").unwrap(), [0, 1, 2, 3]);
        assert_eq!(base64_decode("-_8=").unwrap(), [0xfb, 0xff]);
        assert_eq!(base64_decode("+/8=").unwrap(), [0xfb, 0xff]);
        assert!(base64_decode("a$").is_none());
        let dir = Path::new("");
        assert_eq!(read_uri("data:,a%20b", dir).unwrap(), b"a b");
        assert_eq!(read_uri("data:text/plain;base64,aGk=", dir).unwrap(), b"hi");
        let e = read_uri("no%20such%20file.bin", dir).unwrap_err();
        assert!(e.contains("cannot read no such file.bin"), "{e}");
    }
}
