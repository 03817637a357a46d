//! `fmuResourceLocation`: a file URI to a local path.

use std::path::PathBuf;

/// Decodes `%XX` escapes; `None` on a malformed escape or a result that is not UTF-8.
pub fn percent_decode(s: &str) -> Option<String> {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = s.get(i + 1..i + 3)?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// The local path of a `file:` URI: `file:///abs/path`, `file://localhost/abs/path` or
/// `file:/abs/path`, percent-decoded. `Err` says why another URI is not usable.
pub fn file_uri_to_path(uri: &str) -> Result<PathBuf, String> {
    let rest = uri
        .strip_prefix("file:")
        .or_else(|| uri.strip_prefix("FILE:"))
        .ok_or_else(|| format!("`{uri}` is not a file: URI"))?;
    let path = if let Some(authority_and_path) = rest.strip_prefix("//") {
        let (host, path) = match authority_and_path.find('/') {
            Some(k) => authority_and_path.split_at(k),
            None => return Err(format!("`{uri}` has no path")),
        };
        if !(host.is_empty() || host.eq_ignore_ascii_case("localhost")) {
            return Err(format!("`{uri}` names the remote host `{host}`"));
        }
        path
    } else if rest.starts_with('/') {
        rest
    } else {
        return Err(format!("`{uri}` is not an absolute file URI"));
    };
    let decoded = percent_decode(path).ok_or_else(|| format!("`{uri}` has a bad %-escape"))?;
    Ok(PathBuf::from(decoded))
}

/// The existing folder a `fmuResourceLocation` names, or why it is not one (naming the path).
pub fn resource_folder(uri: &str) -> Result<PathBuf, String> {
    let path = file_uri_to_path(uri)?;
    match std::fs::metadata(&path) {
        Ok(m) if m.is_dir() => Ok(path),
        Ok(_) => Err(format!("{} (from `{uri}`) is not a folder", path.display())),
        Err(e) => Err(format!("{} (from `{uri}`): {e}", path.display())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accepts_the_three_spellings_and_decodes() {
        let want = PathBuf::from("/tmp/my fmu/resources");
        for uri in [
            "file:///tmp/my%20fmu/resources",
            "file://localhost/tmp/my%20fmu/resources",
            "file:/tmp/my%20fmu/resources",
        ] {
            assert_eq!(file_uri_to_path(uri).unwrap(), want, "{uri}");
        }
        assert_eq!(file_uri_to_path("file:///a/%C3%A9").unwrap(), PathBuf::from("/a/é"));
    }

    #[test]
    fn refuses_what_is_no_local_path() {
        for uri in ["http://x/y", "file://server/share", "file:relative", "file:///bad%zz", "file:///%"] {
            assert!(file_uri_to_path(uri).is_err(), "{uri}");
        }
    }
}
