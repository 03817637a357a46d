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

/// How a platform spells a local path.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PathStyle {
    /// `/abs/path`.
    Unix,
    /// `C:\abs\path`, or a share `\\server\share\path` (UNC).
    Windows,
}

impl PathStyle {
    /// The style of the platform this binary runs on.
    pub const HOST: PathStyle = if cfg!(windows) { PathStyle::Windows } else { PathStyle::Unix };
}

/// The local path of a `file:` URI (RFC 8089) on the platform this binary runs on, see
/// [`file_uri_to_path_as`].
pub fn file_uri_to_path(uri: &str) -> Result<PathBuf, String> {
    file_uri_to_path_as(uri, PathStyle::HOST).map(PathBuf::from)
}

/// The local path of a `file:` URI as `style` spells it, percent-decoded (UTF-8, so names
/// beyond ASCII too). Accepted: `file:///abs/path`, `file://localhost/abs/path`,
/// `file:/abs/path`; for Windows also a drive (`file:///C:/x`, `file:/C:/x`, `file:C:/x`,
/// `file://localhost/C:/x`, the old `file:///C|/x`) and a share (`file://server/share/x`,
/// `file:////server/share/x`). `Err` says why another URI is not usable.
pub fn file_uri_to_path_as(uri: &str, style: PathStyle) -> Result<String, String> {
    let rest = uri
        .get(..5)
        .filter(|scheme| scheme.eq_ignore_ascii_case("file:"))
        .map(|_| &uri[5..])
        .ok_or_else(|| format!("`{uri}` is not a file: URI"))?;
    let windows = style == PathStyle::Windows;
    // (host, path): an empty host is this machine.
    let (host, path) = if let Some(authority_and_path) = rest.strip_prefix("//") {
        match authority_and_path.find('/') {
            // `file:////server/share`: a share written as a path (RFC 8089, E.3.2).
            Some(0) if windows && authority_and_path.starts_with("//") => {
                let share = &authority_and_path[2..];
                let k = share.find('/').ok_or_else(|| format!("`{uri}` names a server but no share"))?;
                share.split_at(k)
            }
            Some(k) => authority_and_path.split_at(k),
            None => return Err(format!("`{uri}` has no path")),
        }
    } else if rest.starts_with('/') || (windows && drive(rest).is_some()) {
        ("", rest)
    } else {
        return Err(format!("`{uri}` is not an absolute file URI"));
    };
    let decoded = percent_decode(path).ok_or_else(|| format!("`{uri}` has a bad %-escape"))?;
    let local = host.is_empty() || host.eq_ignore_ascii_case("localhost");
    match style {
        PathStyle::Unix if local => Ok(decoded),
        PathStyle::Unix => Err(format!("`{uri}` names the remote host `{host}`")),
        PathStyle::Windows => {
            let host = percent_decode(host).ok_or_else(|| format!("`{uri}` has a bad %-escape"))?;
            let backslashed = |p: &str| p.replace('/', "\\");
            if !local {
                return Ok(format!("\\\\{host}{}", backslashed(&decoded)));
            }
            let on_drive = decoded.strip_prefix('/').unwrap_or(&decoded);
            let letter = drive(on_drive).ok_or_else(|| format!("`{uri}` names no drive (a Windows path needs one)"))?;
            Ok(format!("{letter}:{}", backslashed(&on_drive[2..])))
        }
    }
}

/// The drive letter `path` starts with (`C:` or the old `C|`, then the end or a `/`).
fn drive(path: &str) -> Option<char> {
    let mut chars = path.chars();
    let letter = chars.next().filter(char::is_ascii_alphabetic)?;
    matches!(chars.next(), Some(':' | '|')).then_some(())?;
    matches!(chars.next(), None | Some('/')).then_some(letter)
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
    fn windows_paths_take_their_drive_or_share_and_backslashes() {
        let win = |uri: &str| file_uri_to_path_as(uri, PathStyle::Windows);
        for uri in [
            "file:///C:/Users/me/my%20fmu/resources",
            "file:/C:/Users/me/my%20fmu/resources",
            "file:C:/Users/me/my%20fmu/resources",
            "file://localhost/C:/Users/me/my%20fmu/resources",
            "FILE:///C|/Users/me/my%20fmu/resources",
            "file:///C%3A/Users/me/my%20fmu/resources",
        ] {
            assert_eq!(win(uri).unwrap(), r"C:\Users\me\my fmu\resources", "{uri}");
        }
        assert_eq!(win("file://server/share/fmus/x/resources").unwrap(), r"\\server\share\fmus\x\resources");
        assert_eq!(win("file:////server/share/x").unwrap(), r"\\server\share\x");
        assert_eq!(win("file:///D:/%C3%A9t%C3%A9/%E6%97%A5").unwrap(), "D:\\été\\日");
        assert_eq!(win("file:///c:").unwrap(), "c:");
        for uri in
            ["file:///Users/me", "file:relative", "file:///C:x", "file:////server", "http://x/C:/y", "file:///C:/%zz"]
        {
            assert!(win(uri).is_err(), "{uri}");
        }
        // The same URIs on a Unix host: a drive is no drive there.
        assert_eq!(file_uri_to_path_as("file:///C:/x", PathStyle::Unix).unwrap(), "/C:/x");
        assert!(file_uri_to_path_as("file://server/share", PathStyle::Unix).is_err());
    }

    #[test]
    fn refuses_what_is_no_local_path() {
        for uri in ["http://x/y", "file://server/share", "file:relative", "file:///bad%zz", "file:///%"] {
            assert!(file_uri_to_path(uri).is_err(), "{uri}");
        }
    }
}
