//! The allow list: which peers may connect, as CIDR networks. A peer outside it is refused
//! before any byte is read from it or forwarded for it.

use ipnet::IpNet;
use std::net::IpAddr;

/// Peers allowed to connect.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AllowList {
    /// The networks; a peer inside any of them is allowed.
    nets: Vec<IpNet>,
}

/// Parses one CIDR network (`10.0.0.0/24`, `::1/128`) or a bare address (a host).
pub fn parse_net(text: &str) -> Result<IpNet, String> {
    let t = text.trim();
    if let Ok(net) = t.parse::<IpNet>() {
        if net.trunc() != net {
            return Err(format!(
                "`{t}` has host bits set; did you mean {}?",
                net.trunc()
            ));
        }
        return Ok(net);
    }
    if let Ok(addr) = t.parse::<IpAddr>() {
        return Ok(IpNet::from(addr));
    }
    Err(format!(
        "`{t}` is not a CIDR network (e.g. 192.168.125.0/24) or an IP address"
    ))
}

impl AllowList {
    /// An allow list of these networks.
    pub fn new(nets: Vec<IpNet>) -> AllowList {
        AllowList { nets }
    }

    /// Whether `peer` may connect. An IPv4 peer seen through an IPv6 socket
    /// (`::ffff:a.b.c.d`) is judged by its IPv4 address.
    pub fn allows(&self, peer: IpAddr) -> bool {
        let peer = peer.to_canonical();
        self.nets.iter().any(|n| n.contains(&peer))
    }

    /// The networks, for the log.
    pub fn nets(&self) -> &[IpNet] {
        &self.nets
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn list(nets: &[&str]) -> AllowList {
        AllowList::new(nets.iter().map(|n| parse_net(n).unwrap()).collect())
    }

    fn ip(s: &str) -> IpAddr {
        s.parse().unwrap()
    }

    #[test]
    fn loopback_default_allows_loopback_and_nothing_else() {
        let l = list(&crate::config::daemon::DEFAULT_ALLOW);
        for ok in ["127.0.0.1", "127.1.2.3", "::1", "::ffff:127.0.0.1"] {
            assert!(l.allows(ip(ok)), "{ok}");
        }
        for no in [
            "192.168.125.1",
            "10.0.0.1",
            "::2",
            "::ffff:10.0.0.1",
            "0.0.0.0",
        ] {
            assert!(!l.allows(ip(no)), "{no}");
        }
    }

    #[test]
    fn a_cell_network_excludes_its_neighbours() {
        let l = list(&["192.168.125.0/24", "10.1.2.3"]);
        assert!(l.allows(ip("192.168.125.77")));
        assert!(!l.allows(ip("192.168.126.1")));
        assert!(l.allows(ip("10.1.2.3")));
        assert!(!l.allows(ip("10.1.2.4")));
        assert!(!l.allows(ip("127.0.0.1")));
    }

    #[test]
    fn malformed_networks_are_refused_with_a_hint() {
        assert!(parse_net("192.168.125.1/24")
            .unwrap_err()
            .contains("192.168.125.0/24"));
        assert!(parse_net("10.0.0.0/33").is_err());
        assert!(parse_net("cell-a").is_err());
        assert_eq!(parse_net(" ::1 ").unwrap().prefix_len(), 128);
    }
}
