//! The host's own addresses, to check `ros.interfaces` against before DDS
//! opens: RustDDS given an address no interface has binds nothing useful and
//! runs deaf, with nothing in the log. Enumerated with `netdev`, the crate
//! RustDDS itself lists interfaces with.

use std::net::IpAddr;

/// An address of `ros.interfaces` that no interface of this host has.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "ros.interfaces[{index}]: {address} is not an address of this host (its interfaces have {})",
    list(.host)
)]
pub struct NotOnHost {
    /// Its index in `ros.interfaces`.
    pub index: usize,
    /// The address.
    pub address: IpAddr,
    /// The addresses this host has.
    pub host: Vec<IpAddr>,
}

fn list(addrs: &[IpAddr]) -> String {
    if addrs.is_empty() {
        return "no address".into();
    }
    addrs
        .iter()
        .map(|a| a.to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

/// Every IPv4 and IPv6 address of this host's interfaces (up or not).
pub fn host_addresses() -> Vec<IpAddr> {
    let mut addrs: Vec<IpAddr> = Vec::new();
    for iface in netdev::get_interfaces() {
        addrs.extend(iface.ipv4.iter().map(|n| IpAddr::V4(n.addr())));
        addrs.extend(iface.ipv6.iter().map(|n| IpAddr::V6(n.addr())));
    }
    addrs.sort();
    addrs.dedup();
    addrs
}

/// The entries of `wanted` that are not among `host`.
pub fn not_among(wanted: &[IpAddr], host: &[IpAddr]) -> Vec<NotOnHost> {
    wanted
        .iter()
        .enumerate()
        .filter(|(_, a)| !host.contains(a))
        .map(|(index, &address)| NotOnHost {
            index,
            address,
            host: host.to_vec(),
        })
        .collect()
}

/// The entries of `wanted` that no interface of this host has.
pub fn not_on_this_host(wanted: &[IpAddr]) -> Vec<NotOnHost> {
    if wanted.is_empty() {
        return Vec::new();
    }
    not_among(wanted, &host_addresses())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loopback_is_on_this_host_and_a_documentation_address_is_not() {
        let host = host_addresses();
        assert!(host.contains(&"127.0.0.1".parse().unwrap()), "{host:?}");
        // 192.0.2.1 is TEST-NET-1 (RFC 5737): no host has it.
        let wanted: Vec<IpAddr> = vec!["127.0.0.1".parse().unwrap(), "192.0.2.1".parse().unwrap()];
        let missing = not_on_this_host(&wanted);
        assert_eq!(missing.len(), 1, "{missing:?}");
        let text = missing[0].to_string();
        assert!(
            text.starts_with(
                "ros.interfaces[1]: 192.0.2.1 is not an address of this host (its interfaces have "
            ) && text.contains("127.0.0.1"),
            "{text}"
        );
        assert!(not_on_this_host(&[]).is_empty());
    }

    #[test]
    fn a_host_without_addresses_is_said_so() {
        let missing = not_among(&["::1".parse().unwrap()], &[]);
        assert!(
            missing[0]
                .to_string()
                .ends_with("(its interfaces have no address)")
        );
    }
}
