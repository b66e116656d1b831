//! MAVLink framing for the connections we drive ourselves (serial ports, UDP): encoding a
//! message with our sequence numbers and signature, and splitting one UDP datagram into the
//! frames it holds.
//!
//! UDP keeps datagram boundaries, and MAVLink over UDP puts whole frames in a datagram. Decoding
//! each datagram on its own means junk before a frame (a bit error, a stray 0xFD with a large
//! length byte) is dropped with its datagram instead of waiting, as a byte stream would, for
//! bytes from the next datagrams to complete a frame that is not one: good frames are never held
//! back by a bad one.

use std::sync::atomic::{AtomicU8, Ordering};

use mavlink::dialects::ardupilotmega::MavMessage;
use mavlink::error::MessageWriteError;
use mavlink::{
    MAVLinkMessageRaw, MAVLinkV1MessageRaw, MAVLinkV2MessageRaw, MavHeader, MavlinkVersion,
    SigningData,
};

use super::signing::SigningKey;

const STX_V1: u8 = 0xFE;
const STX_V2: u8 = 0xFD;

/// Our side of a connection's framing: the sequence counter and the signing state.
pub(crate) struct Framer {
    sequence: AtomicU8,
    signing: Option<SigningData>,
}

impl Framer {
    /// Framing that signs with `signing` (and then accepts only validly signed frames).
    pub(crate) fn new(signing: Option<&SigningKey>) -> Framer {
        Framer {
            sequence: AtomicU8::new(0),
            signing: signing.map(|k| SigningData::from_config(k.config(0))),
        }
    }

    /// The signing state, for readers that check signatures themselves.
    pub(crate) fn signing(&self) -> Option<&SigningData> {
        self.signing.as_ref()
    }

    /// One MAVLink 2 frame of `msg` from `header` with the next sequence number (call it with the
    /// writer held, so sequence numbers follow the order on the wire).
    pub(crate) fn encode(
        &self,
        header: &MavHeader,
        msg: &MavMessage,
    ) -> Result<Vec<u8>, MessageWriteError> {
        let header = MavHeader {
            sequence: self.sequence.fetch_add(1, Ordering::Relaxed),
            ..*header
        };
        let mut out = Vec::with_capacity(64);
        mavlink::write_versioned_msg_signed(
            &mut out,
            MavlinkVersion::V2,
            header,
            msg,
            self.signing.as_ref(),
        )?;
        Ok(out)
    }

    /// Whether a CRC-valid frame is acceptable: any version unsigned; with a key, only MAVLink 2
    /// frames with a valid signature (MAVLink 1 cannot carry one).
    fn accepts(&self, frame: &MAVLinkMessageRaw) -> bool {
        match (&self.signing, frame) {
            (None, _) => true,
            (Some(_), MAVLinkMessageRaw::V1(_)) => false,
            (Some(signing), MAVLinkMessageRaw::V2(raw)) => signing.verify_signature(raw),
        }
    }

    /// The acceptable frames of one datagram, in order, and the senders (system, component) of
    /// every CRC-valid frame in it, signed or not, in order, repeats included. Each candidate
    /// start byte is tried once and a frame is checked within its own bytes, so the work is
    /// bounded by 280 × the datagram's length, and nothing is carried over to the next datagram.
    pub(crate) fn frames(&self, datagram: &[u8]) -> (Vec<MAVLinkMessageRaw>, Vec<(u32, u8)>) {
        let mut out = Vec::new();
        let mut senders = Vec::new();
        let mut at = 0;
        while at < datagram.len() {
            match frame_at(&datagram[at..]) {
                Some((frame, len)) => {
                    senders.push((frame.system_id(), frame.component_id()));
                    if self.accepts(&frame) {
                        out.push(frame);
                    }
                    at += len;
                }
                None => at += 1,
            }
        }
        (out, senders)
    }
}

/// The CRC-valid frame that starts at `bytes[0]` and its length, if there is one.
fn frame_at(bytes: &[u8]) -> Option<(MAVLinkMessageRaw, usize)> {
    match *bytes.first()? {
        STX_V2 => {
            // The header must be there before the flags and length can be trusted.
            let iflags = *bytes.get(2)?;
            if iflags & !mavlink::consts::v2::SUPPORTED_IFLAGS != 0 || bytes.len() < 12 {
                return None;
            }
            let mut raw = MAVLinkV2MessageRaw::new();
            let n = bytes.len().min(raw.as_slice().len());
            raw.as_mut_slice()[..n].copy_from_slice(&bytes[..n]);
            let len = raw.raw_bytes().len();
            (len <= bytes.len() && raw.has_valid_crc::<MavMessage>())
                .then_some((MAVLinkMessageRaw::V2(raw), len))
        }
        STX_V1 => {
            let mut raw = MAVLinkV1MessageRaw::new();
            if bytes.len() < 8 {
                return None;
            }
            let n = bytes.len().min(raw.as_slice().len());
            raw.as_mut_slice()[..n].copy_from_slice(&bytes[..n]);
            let len = raw.raw_bytes().len();
            (len <= bytes.len() && raw.has_valid_crc::<MavMessage>())
                .then_some((MAVLinkMessageRaw::V1(raw), len))
        }
        _ => None,
    }
}

/// The name of a frame's message (for tests of what was decoded).
#[cfg(test)]
fn name_of(frame: &MAVLinkMessageRaw) -> &'static str {
    <MavMessage as mavlink::Message>::parse(
        match frame {
            MAVLinkMessageRaw::V1(_) => MavlinkVersion::V1,
            MAVLinkMessageRaw::V2(_) => MavlinkVersion::V2,
        },
        frame.message_id(),
        frame.payload(),
    )
    .map(|m| mavlink::Message::message_name(&m))
    .unwrap_or("?")
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::ardupilotmega::{MavAutopilot, MavType};

    fn header() -> MavHeader {
        MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: 0,
        }
    }

    fn heartbeat() -> MavMessage {
        MavMessage::HEARTBEAT(crate::link::testutil::heartbeat(
            MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            MavType::MAV_TYPE_QUADROTOR,
            false,
            0,
        ))
    }

    fn hb() -> Vec<u8> {
        Framer::new(None).encode(&header(), &heartbeat()).unwrap()
    }

    #[test]
    fn junk_with_frame_markers_costs_only_itself() {
        let framer = Framer::new(None);
        // A false v2 marker claiming 255 payload bytes, a false v1 one, then two real frames.
        let mut dgram = vec![STX_V2, 255, 0, 0, 0, 0, 0, 0, 0, 0, STX_V1, 200, 7];
        dgram.extend(hb());
        dgram.extend(hb());
        let frames = framer.frames(&dgram).0;
        assert_eq!(frames.len(), 2);
        assert!(frames.iter().all(|f| name_of(f) == "HEARTBEAT"));
        // A frame cut by the end of its datagram is dropped there, never completed by the next.
        let whole = hb();
        assert!(framer.frames(&whole[..whole.len() - 1]).1.is_empty());
        assert_eq!(framer.frames(&whole).0.len(), 1);
        // One flipped bit fails the CRC; the frame after it still decodes.
        let mut bad = hb();
        bad[12] ^= 0x10;
        bad.extend(hb());
        assert_eq!(framer.frames(&bad).0.len(), 1);
        // The longest frame a header can claim (signed, 32-bit system id, 255 bytes), over a
        // datagram of frame markers: nothing decodes, nothing panics.
        let mut markers = vec![STX_V2, 255, 0x03];
        markers.resize(2000, STX_V2);
        let (frames, senders) = framer.frames(&markers);
        assert!(frames.is_empty() && senders.is_empty());
        let (frames, senders) = framer.frames(&[STX_V1; 600]);
        assert!(frames.is_empty() && senders.is_empty());
    }

    #[test]
    fn a_key_takes_only_validly_signed_mavlink_2() {
        let key = SigningKey::from_passphrase("field");
        let signed = Framer::new(Some(&key));
        let ours = signed.encode(&header(), &heartbeat()).unwrap();
        let receiver = Framer::new(Some(&key));
        assert_eq!(receiver.frames(&ours).0.len(), 1);
        let (frames, senders) = receiver.frames(&hb());
        assert!(frames.is_empty(), "unsigned accepted");
        assert_eq!(senders, [(1, 1)], "its sender is still heard");
        let other = Framer::new(Some(&SigningKey::from_passphrase("other")));
        assert!(other.frames(&ours).0.is_empty(), "wrong key accepted");
        assert_eq!(Framer::new(None).frames(&ours).0.len(), 1);
    }
}
