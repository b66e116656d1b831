//! Where a `udpin` connection sends each message: one reply address per system/component heard,
//! and MAVLink's routing rule over them (a message goes where its target was heard; broadcasts,
//! and messages for a target not heard, go to every address). Two autopilots, or a camera
//! streaming to the same port, then never get each other's messages, as they did when every
//! reply went to whoever sent last.

use std::net::SocketAddr;

/// How many senders are remembered: a bound on what a crowded (or hostile, id-spoofing) link can
/// make us store. When full, the sender heard longest ago is forgotten; its messages then go to
/// every address until it is heard again.
const MAX_ROUTES: usize = 64;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Route {
    system: u32,
    component: u8,
    addr: SocketAddr,
    /// When it was last heard, in `learn` calls.
    heard: u64,
}

/// The reply addresses of the senders heard on a socket.
#[derive(Debug, Default)]
pub(crate) struct Routes {
    routes: Vec<Route>,
    clock: u64,
}

impl Routes {
    /// Records that `system`/`component` sent from `addr` (it moves there if it was elsewhere).
    pub(crate) fn learn(&mut self, system: u32, component: u8, addr: SocketAddr) {
        self.clock += 1;
        let heard = self.clock;
        if let Some(route) = self
            .routes
            .iter_mut()
            .find(|r| (r.system, r.component) == (system, component))
        {
            route.addr = addr;
            route.heard = heard;
            return;
        }
        let route = Route {
            system,
            component,
            addr,
            heard,
        };
        if self.routes.len() < MAX_ROUTES {
            self.routes.push(route);
        } else if let Some(oldest) = self.routes.iter_mut().min_by_key(|r| r.heard) {
            *oldest = route;
        }
    }

    /// The addresses a message for `target_system`/`target_component` goes to (0 = every system
    /// or every component, as MAVLink broadcasts): the target's own address when it was heard,
    /// else those of its system's components, else every address. Each address once; empty only
    /// while nobody was heard.
    pub(crate) fn destinations(&self, target_system: u8, target_component: u8) -> Vec<SocketAddr> {
        let system = u32::from(target_system);
        let pick = |keep: &dyn Fn(&Route) -> bool| -> Vec<SocketAddr> {
            let mut out: Vec<SocketAddr> = Vec::new();
            for r in self.routes.iter().filter(|r| keep(r)) {
                if !out.contains(&r.addr) {
                    out.push(r.addr);
                }
            }
            out
        };
        if target_system != 0 {
            if target_component != 0 {
                let exact = pick(&|r| r.system == system && r.component == target_component);
                if !exact.is_empty() {
                    return exact;
                }
            }
            let same_system = pick(&|r| r.system == system);
            if !same_system.is_empty() {
                return same_system;
            }
        }
        pick(&|_| true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn addr(port: u16) -> SocketAddr {
        SocketAddr::from(([127, 0, 0, 1], port))
    }

    #[test]
    fn each_message_goes_where_its_target_was_heard() {
        let mut routes = Routes::default();
        assert!(routes.destinations(1, 1).is_empty(), "nobody heard yet");
        routes.learn(1, 1, addr(1));
        routes.learn(2, 1, addr(2));
        routes.learn(1, 100, addr(3));
        assert_eq!(routes.destinations(1, 1), [addr(1)]);
        assert_eq!(routes.destinations(2, 1), [addr(2)]);
        assert_eq!(routes.destinations(1, 100), [addr(3)]);
        // A component of system 1 not heard: system 1's addresses; system 1, any component: all
        // of them; an unknown system, or a broadcast: everyone.
        assert_eq!(routes.destinations(1, 154), [addr(1), addr(3)]);
        assert_eq!(routes.destinations(1, 0), [addr(1), addr(3)]);
        assert_eq!(routes.destinations(9, 1), [addr(1), addr(2), addr(3)]);
        assert_eq!(routes.destinations(0, 0), [addr(1), addr(2), addr(3)]);
        // A sender that moves is followed; an address shared by two senders is sent to once.
        routes.learn(2, 1, addr(1));
        assert_eq!(routes.destinations(2, 1), [addr(1)]);
        assert_eq!(routes.destinations(0, 0), [addr(1), addr(3)]);
    }

    #[test]
    fn a_flood_of_senders_is_bounded_and_forgets_the_oldest() {
        let mut routes = Routes::default();
        routes.learn(1, 1, addr(1));
        for i in 0..MAX_ROUTES as u32 - 1 {
            routes.learn(100 + i, 1, addr(2));
        }
        // Full: the vehicle, heard again, stays; the next newcomer evicts the oldest stranger.
        routes.learn(1, 1, addr(1));
        routes.learn(200, 1, addr(3));
        assert_eq!(routes.routes.len(), MAX_ROUTES);
        assert_eq!(routes.destinations(1, 1), [addr(1)]);
        assert_eq!(routes.destinations(200, 1), [addr(3)]);
        // The evicted one (system 100, heard first after the vehicle) now goes to everyone.
        let mut all = routes.destinations(100, 1);
        all.sort();
        assert_eq!(all, [addr(1), addr(2), addr(3)]);
    }
}
