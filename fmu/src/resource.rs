//! The `fmuResourceLocation` argument of `fmi2Instantiate`, read tolerantly: importers pass
//! `file:///abs` (fmpy, FMIL), `file:////abs` (OMSimulator), `file:/abs`,
//! `file://localhost/abs`, percent-encoded or not, with or without a trailing slash, or a plain
//! path, NULL or "". The balance models need no resources, so an unreadable location is only
//! remembered as "none", never an error.

use std::path::PathBuf;

/// Decodes `%XX` escapes; malformed escapes stay as they are.
fn percent_decode(text: &str) -> Vec<u8> {
    let bytes = text.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            let hex = std::str::from_utf8(&bytes[i + 1..i + 3])
                .ok()
                .and_then(|h| u8::from_str_radix(h, 16).ok());
            if let Some(b) = hex {
                out.push(b);
                i += 3;
                continue;
            }
        }
        out.push(bytes[i]);
        i += 1;
    }
    out
}

#[cfg(unix)]
fn path_from_bytes(bytes: Vec<u8>) -> PathBuf {
    use std::os::unix::ffi::OsStringExt;
    PathBuf::from(std::ffi::OsString::from_vec(bytes))
}

#[cfg(not(unix))]
fn path_from_bytes(bytes: Vec<u8>) -> PathBuf {
    PathBuf::from(String::from_utf8_lossy(&bytes).into_owned())
}

/// The resources folder named by `location`, if it names a local one.
pub fn resource_dir(location: Option<&str>) -> Option<PathBuf> {
    let text = location?.trim();
    if text.is_empty() {
        return None;
    }
    let Some(rest) = text
        .get(..5)
        .filter(|s| s.eq_ignore_ascii_case("file:"))
        .map(|_| &text[5..])
    else {
        // Not a file URI: a plain path (Windows drive letters included) is taken as it is.
        return Some(PathBuf::from(text));
    };
    let path = if let Some(after) = rest.strip_prefix("//") {
        if after.starts_with('/') {
            // file:///abs or file:////abs: an empty authority; extra slashes collapse.
            format!("/{}", after.trim_start_matches('/'))
        } else {
            let (host, tail) = after.split_once('/').unwrap_or((after, ""));
            if !host.is_empty() && !host.eq_ignore_ascii_case("localhost") {
                return None; // a remote host: not a folder we can read
            }
            format!("/{tail}")
        }
    } else {
        // file:/abs (or the rare relative file:x): no authority.
        rest.to_string()
    };
    Some(path_from_bytes(percent_decode(&path)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(s: &str) -> Option<String> {
        resource_dir(Some(s)).map(|p| p.to_string_lossy().into_owned())
    }

    #[test]
    fn importers_uri_variants_all_name_the_same_folder() {
        for uri in [
            "file:///tmp/fmu/resources",
            "file:////tmp/fmu/resources",
            "file:/tmp/fmu/resources",
            "file://localhost/tmp/fmu/resources",
            "FILE:///tmp/fmu/resources",
            "/tmp/fmu/resources",
        ] {
            assert_eq!(dir(uri).as_deref(), Some("/tmp/fmu/resources"), "{uri}");
        }
        assert_eq!(
            dir("file:///tmp/fmu/resources/").as_deref(),
            Some("/tmp/fmu/resources/")
        );
    }

    #[test]
    fn percent_escapes_are_decoded_and_bad_ones_kept() {
        assert_eq!(
            dir("file:///tmp/my%20fmu/res").as_deref(),
            Some("/tmp/my fmu/res")
        );
        assert_eq!(
            dir("file:///tmp/100%/x%2").as_deref(),
            Some("/tmp/100%/x%2")
        );
        assert_eq!(dir("file:///tmp/%zz").as_deref(), Some("/tmp/%zz"));
    }

    #[test]
    fn missing_or_remote_locations_are_none() {
        assert_eq!(resource_dir(None), None);
        assert_eq!(dir(""), None);
        assert_eq!(dir("   "), None);
        assert_eq!(dir("file://server/share/x"), None);
    }
}
