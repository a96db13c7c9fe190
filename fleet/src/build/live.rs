//! `[live]`: the origins and host names the live view accepts besides its own (docs/live.md,
//! "Who may connect"). Each is checked for its shape here, where the file's spans are, so a
//! typo is an error at its line rather than a browser refused in the middle of a flight.

use toml::Spanned;

use crate::diagnostic::Diagnostic;
use crate::fleet::LiveAccess;
use crate::schema::RawFleet;

pub(super) fn access(raw: &RawFleet, out: &mut Vec<Diagnostic>) -> LiveAccess {
    let Some(live) = &raw.live else { return LiveAccess::default() };
    let live = live.get_ref();
    let allowed_origins = list(&live.allowed_origins)
        .iter()
        .filter_map(|o| {
            origin(o.get_ref()).map_err(|why| {
                out.push(Diagnostic::error(o.span(), format!("`allowed_origins`: {why}")).help(
                    "write an origin as a browser sends it: scheme://host[:port], e.g. \"https://foxglove.example.org\", or \"null\"",
                ))
            })
            .ok()
        })
        .collect();
    let allowed_hosts = list(&live.allowed_hosts)
        .iter()
        .filter_map(|h| {
            host(h.get_ref()).map_err(|why| {
                out.push(Diagnostic::error(h.span(), format!("`allowed_hosts`: {why}")).help(
                    "write a host name without scheme or port, e.g. \"lab-pc.local\" (the view's port is added)",
                ))
            })
            .ok()
        })
        .collect();
    LiveAccess { allowed_origins, allowed_hosts }
}

fn list(v: &Option<Spanned<Vec<Spanned<String>>>>) -> &[Spanned<String>] {
    v.as_ref().map_or(&[][..], |l| l.get_ref().as_slice())
}

/// An origin as browsers serialise it (RFC 6454): `scheme://host[:port]`, or `null` for an
/// opaque one; lowercased, a trailing `/` dropped.
fn origin(text: &str) -> Result<String, String> {
    let o = text.trim().trim_end_matches('/').to_ascii_lowercase();
    if o == "null" || o == "file:" {
        return Ok(if o == "file:" { "file://".to_owned() } else { o });
    }
    let Some((scheme, rest)) = o.split_once("://") else {
        return Err(format!("{text:?} is not an origin (scheme://host[:port])"));
    };
    let scheme_ok = scheme.chars().next().is_some_and(|c| c.is_ascii_lowercase())
        && scheme.chars().all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c));
    if !scheme_ok {
        return Err(format!("{text:?} has no valid scheme"));
    }
    if scheme == "file" && rest.is_empty() {
        return Ok("file://".to_owned());
    }
    if rest.is_empty() || rest.contains(['/', '?', '#', '@', ' ']) {
        return Err(format!("{text:?} is not an origin: no path, query or user, just scheme://host[:port]"));
    }
    Ok(o)
}

/// A host name or IP address, lowercase, without a port.
fn host(text: &str) -> Result<String, String> {
    let h = text.trim().trim_end_matches('.').to_ascii_lowercase();
    let bracketed =
        h.starts_with('[') && h.ends_with(']') && h[1..h.len() - 1].parse::<std::net::Ipv6Addr>().is_ok();
    let name = !h.is_empty()
        && h.len() <= 253
        && h.split('.').all(|l| !l.is_empty() && l.chars().all(|c| c.is_ascii_alphanumeric() || c == '-'));
    if bracketed || name {
        Ok(h)
    } else {
        Err(format!("{text:?} is not a host name (letters, digits, `-` and `.`, no port)"))
    }
}

#[cfg(test)]
mod tests {
    use crate::testkit::BASE;

    fn access(section: &str) -> Result<crate::LiveAccess, Vec<(usize, String)>> {
        let text = format!("{BASE}[live]\n{section}\n");
        let c = crate::check_str(&text, "t.toml");
        let lines = |c: &crate::Checked| {
            c.diagnostics.items.iter().map(|d| (c.diagnostics.position(d).line, d.message.clone())).collect()
        };
        c.fleet.as_ref().map(|f| f.live.clone()).ok_or_else(|| lines(&c))
    }

    #[test]
    fn origins_and_hosts_are_normalised_and_malformed_ones_are_errors_at_their_line() {
        let a = access(
            "allowed_origins = [\"HTTPS://Foxglove.Example.org/\", \"http://localhost:8080\", \"null\", \"file://\"]\n\
             allowed_hosts = [\"Lab-PC.local\", \"[::1]\"]",
        )
        .unwrap();
        assert_eq!(
            a.allowed_origins,
            ["https://foxglove.example.org", "http://localhost:8080", "null", "file://"]
        );
        assert_eq!(a.allowed_hosts, ["lab-pc.local", "[::1]"]);
        assert_eq!(crate::check_str(BASE, "t.toml").fleet.unwrap().live, crate::LiveAccess::default());
        let line = BASE.lines().count() + 2;
        for (section, fragment) in [
            ("allowed_origins = [\"foxglove.dev\"]", "is not an origin"),
            ("allowed_origins = [\"https://app.foxglove.dev/layouts\"]", "no path, query or user"),
            ("allowed_origins = [\"9x://a\"]", "no valid scheme"),
            ("allowed_hosts = [\"lab-pc:8765\"]", "is not a host name"),
            ("allowed_hosts = [\"http://lab\"]", "is not a host name"),
            ("allowed_host = [\"lab\"]", "unknown field `allowed_host`"),
        ] {
            let e = access(section).unwrap_err();
            assert!(e.iter().any(|(l, m)| *l == line && m.contains(fragment)), "{section}: {e:?}");
        }
    }
}
