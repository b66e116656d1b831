//! MAVLink 2 link, mission transfer state machines and the simulated vehicle.
