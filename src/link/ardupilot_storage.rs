//! What ArduPilot keeps of a mission item, param by param: the readback a verified upload must
//! match under [`super::CompareRules::ardupilot`].
//!
//! Derived from `AP_Mission::mavlink_int_to_mission_cmd` (upload: which param goes into which
//! field of `Mission_Command`, and that field's C type) and `AP_Mission::mission_cmd_to_mavlink_int`
//! (download: which field comes back as which param; every other param comes back as 0). A C
//! conversion of a float to an integer field truncates toward zero and, out of range, wraps as the
//! x86 and ARM conversions through a 32-bit integer do. Commands outside the table are unknown to
//! us: their params are not compared, and the report counts them.
//!
//! `AP_Mission::stored_in_location` says which commands keep a frame, latitude, longitude and
//! altitude; the others (NAV_RETURN_TO_LAUNCH, DO_JUMP, CONDITION_DELAY, ...) come back in frame 0
//! at 0, 0, 0, and their position fields are not compared.

/// How one param is kept.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Slot {
    /// Not kept: read back as 0.
    Zero,
    /// A `float` field: read back as sent.
    F32,
    /// A `uint8_t` field.
    U8,
    /// An `int8_t` field.
    I8,
    /// A `uint16_t` field (most often `p1`).
    U16,
    /// An `int16_t` field.
    I16,
    /// A `uint16_t` limited to 255 (ArduPlane's acceptance and pass-by radii in one `p1`).
    U16Max255,
    /// A `uint16_t` of the absolute value, read back with the sent sign (a loiter radius whose
    /// sign is the direction, kept as `loiter_ccw`).
    AbsU16Signed,
    /// A `uint16_t` of the absolute value kept in `p1`'s high byte, read back with the sign
    /// (LOITER_TURNS' radius).
    AbsHighByteSigned,
    /// A `uint16_t` kept in `p1`'s low byte (LOITER_TURNS' number of turns).
    LowByte,
    /// Only the sign, as `loiter_ccw` (`param < 0`): read back as -1 or 1.
    Direction,
    /// Only `is_negative(param)`, as `loiter_ccw`: read back as -1 or 1 (NAV_LAND's yaw direction).
    NegativeDirection,
    /// Only `param > 0`, as `loiter_xtrack`: read back as 1 or 0.
    Positive,
}

/// The four params' slots of `command`, or `None` for a command outside the table.
fn slots(command: u16, fixed_wing: bool) -> Option<[Slot; 4]> {
    use Slot::*;
    Some(match command {
        16 if fixed_wing => [Zero, U16Max255, U16Max255, Zero], // NAV_WAYPOINT
        16 => [U16, Zero, Zero, Zero],                          // hold time, s
        17 => [Zero, Zero, AbsU16Signed, Zero],                 // NAV_LOITER_UNLIM
        18 => [LowByte, Zero, AbsHighByteSigned, Positive],     // NAV_LOITER_TURNS
        19 => [U16, Zero, Direction, Positive],                 // NAV_LOITER_TIME
        20 | 189 | 191 => [Zero; 4], // NAV_RETURN_TO_LAUNCH, DO_LAND_START, DO_GO_AROUND
        21 => [U16, Zero, Zero, NegativeDirection], // NAV_LAND
        22 | 30 | 82 | 92 => [U16, Zero, Zero, Zero], // TAKEOFF, CONTINUE_AND_CHANGE_ALT, SPLINE, GUIDED_ENABLE
        31 => [Zero, AbsU16Signed, Zero, Positive],   // NAV_LOITER_TO_ALT
        93 => [F32, I8, I8, I8],                      // NAV_DELAY
        112 | 114 => [F32, Zero, Zero, Zero],         // CONDITION_DELAY, CONDITION_DISTANCE
        115 => [F32, F32, I8, U8],                    // CONDITION_YAW
        176 | 179 | 201 | 207 | 208 | 210 => [U16, Zero, Zero, Zero], // DO_SET_MODE, SET_HOME, SET_ROI, FENCE_ENABLE, PARACHUTE, INVERTED_FLIGHT
        177 => [U16, I16, Zero, Zero], // DO_JUMP: target, repeat count
        178 => [U8, F32, F32, Zero],   // DO_CHANGE_SPEED
        181 | 211 => [U8, U8, Zero, Zero], // DO_SET_RELAY, DO_GRIPPER
        182 => [U8, I16, F32, Zero],   // DO_REPEAT_RELAY
        183 => [U8, U16, Zero, Zero],  // DO_SET_SERVO: channel, PWM
        184 => [U8, U16, I16, F32],    // DO_REPEAT_SERVO
        205 => [F32, F32, F32, Zero],  // DO_MOUNT_CONTROL
        206 => [F32, Zero, Zero, Zero], // DO_SET_CAM_TRIGG_DIST
        222 => [U16, F32, F32, F32],   // DO_GUIDED_LIMITS
        _ => return None,
    })
}

/// A C float-to-integer conversion through a 32-bit integer: truncation toward zero, then the
/// low bits (what an out-of-range value wraps to on the autopilot's processors).
fn c_int(v: f32) -> i64 {
    if v.is_nan() {
        0
    } else {
        i64::from(v as i32)
    }
}

/// The readback of one param as ArduPilot keeps it.
fn readback(slot: Slot, v: f32) -> f32 {
    let u16_of = |v: f32| c_int(v) as u16;
    let sign = |x: f32| if v < 0.0 { -x } else { x };
    match slot {
        Slot::Zero => 0.0,
        Slot::F32 => v,
        Slot::U8 => f32::from(c_int(v) as u8),
        Slot::I8 => f32::from(c_int(v) as i8),
        Slot::U16 => f32::from(u16_of(v)),
        Slot::I16 => f32::from(c_int(v) as i16),
        Slot::U16Max255 => f32::from(u16_of(v).min(255)),
        Slot::AbsU16Signed => sign(f32::from(u16_of(v.abs()))),
        Slot::AbsHighByteSigned => sign(f32::from(u16_of(v.abs()) & 0xFF)),
        Slot::LowByte => f32::from(u16_of(v) & 0xFF),
        Slot::Direction => sign(1.0),
        // AP_Math's is_negative: at or below -FLT_EPSILON.
        Slot::NegativeDirection => {
            if v <= -f32::EPSILON {
                -1.0
            } else {
                1.0
            }
        }
        Slot::Positive => f32::from(u8::from(v > 0.0)),
    }
}

/// What ArduPilot reads back for param `index` (0-3) of `command` uploaded as `sent`; `None` for a
/// command outside the table (its params are not compared). `fixed_wing`: ArduPlane's storage of
/// NAV_WAYPOINT.
pub(crate) fn stored_param(command: u16, index: usize, sent: f32, fixed_wing: bool) -> Option<f32> {
    slots(command, fixed_wing).map(|s| readback(s[index.min(3)], sent))
}

/// Whether ArduPilot keeps a frame and position for `command` (`AP_Mission::stored_in_location`).
pub(crate) fn stores_location(command: u16) -> bool {
    matches!(
        command,
        16 | 17 | 18 | 19 | 21 | 22 | 30 | 31 | 82 | 84 | 85 | 92 | 94 | 179 | 189 | 191 | 201
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The params read back as sent on ArduCopter 4.7 SITL (issue 23): every one is kept.
    #[test]
    fn params_arducopter_keeps_are_kept() {
        for (cmd, i, v) in [
            (19, 0, 129.0), // NAV_LOITER_TIME
            (18, 0, 3.0),   // NAV_LOITER_TURNS
            (177, 0, 4.0),  // DO_JUMP target
            (177, 1, 2.0),  // DO_JUMP repeat
            (112, 0, 7.5),  // CONDITION_DELAY
            (183, 0, 9.0),  // DO_SET_SERVO channel
            (183, 1, 1500.0),
            (16, 0, 5.0), // NAV_WAYPOINT hold
        ] {
            assert_eq!(stored_param(cmd, i, v, false), Some(v), "{cmd} p{}", i + 1);
        }
    }

    #[test]
    fn integer_fields_truncate_and_unkept_params_read_back_zero() {
        assert_eq!(stored_param(16, 0, 3.7, false), Some(3.0));
        assert_eq!(
            stored_param(16, 1, 2.0, false),
            Some(0.0),
            "copters keep no radius"
        );
        assert_eq!(
            stored_param(16, 1, 300.0, true),
            Some(255.0),
            "planes cap at 255"
        );
        assert_eq!(stored_param(183, 0, 300.0, false), Some(44.0), "u8 wraps");
        assert_eq!(
            stored_param(177, 1, -1.0, false),
            Some(-1.0),
            "repeat forever"
        );
        assert_eq!(stored_param(18, 2, -20.0, false), Some(-20.0), "ccw radius");
        assert_eq!(
            stored_param(18, 2, 300.0, false),
            Some(44.0),
            "one byte of radius"
        );
        assert_eq!(stored_param(19, 2, 5.0, false), Some(1.0), "direction only");
        assert_eq!(stored_param(19, 2, -5.0, false), Some(-1.0));
        assert_eq!(stored_param(21, 3, f32::NAN, false), Some(1.0));
        assert_eq!(stored_param(19, 3, 0.3, false), Some(1.0), "xtrack flag");
        assert_eq!(stored_param(20, 0, 9.0, false), Some(0.0));
        assert_eq!(stored_param(42600, 0, 1.0, false), None, "unknown command");
    }

    #[test]
    fn rtl_and_jumps_keep_no_position() {
        assert!(!stores_location(20));
        assert!(!stores_location(177));
        assert!(
            !stores_location(93),
            "NAV_DELAY is a NAV command without a location"
        );
        assert!(stores_location(16) && stores_location(201));
    }
}
