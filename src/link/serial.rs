//! Serial ports: opening one at a baud rate with or without RTS/CTS (8N1, raw, exclusive), the
//! errors that name the port and say what to do, a MAVLink 2 connection over it (framing and
//! signing of the `mavlink` crate's reader and writer), and the list of ports on this machine.
//!
//! The `mavlink` crate's own serial transport always opens without flow control, so the port is
//! opened here with `tokio-serial` and framed with the crate's public reader and writer.

use std::path::Path;

use mavlink::dialects::ardupilotmega::MavMessage;
use mavlink::error::{MessageReadError, MessageWriteError};
use mavlink::{AsyncMavlinkReader, MAVLinkMessageRaw, MavHeader, MavlinkVersion};
use tokio::io::{AsyncWriteExt, ReadHalf, WriteHalf};
use tokio::sync::Mutex;
use tokio_serial::SerialStream;

use super::endpoint::{FlowControl, SerialEndpoint};
use super::framing::Framer;
use super::signing::SigningKey;

/// Why a serial port could not be opened, each with what to do about it.
#[derive(Debug, thiserror::Error)]
pub enum SerialError {
    /// No such device.
    #[error("cannot open {endpoint}: {path} does not exist; {}", ports_hint(ports))]
    NotFound {
        /// The endpoint.
        endpoint: SerialEndpoint,
        /// The device path.
        path: String,
        /// The serial ports there are (as `antplan ports` lists them).
        ports: Vec<PortInfo>,
    },
    /// The user may not open the device.
    #[error(
        "cannot open {endpoint}: permission denied on {path}; add yourself to the dialout group \
         (sudo usermod -aG dialout $USER, then log in again)"
    )]
    PermissionDenied {
        /// The endpoint.
        endpoint: SerialEndpoint,
        /// The device path.
        path: String,
    },
    /// Another program has the port open.
    #[error(
        "cannot open {endpoint}: {path} is busy: another program (ModemManager, a ground station, \
         another antplan) holds it; close it and try again (`sudo systemctl stop ModemManager` \
         if that is the one)"
    )]
    Busy {
        /// The endpoint.
        endpoint: SerialEndpoint,
        /// The device path.
        path: String,
    },
    /// The path exists but is no terminal device.
    #[error(
        "cannot open {endpoint}: {path} is not a serial port; {}",
        ports_hint(ports)
    )]
    NotASerialPort {
        /// The endpoint.
        endpoint: SerialEndpoint,
        /// The device path.
        path: String,
        /// The serial ports there are.
        ports: Vec<PortInfo>,
    },
    /// Anything else the system refused.
    #[error("cannot open {endpoint}: {reason}")]
    Other {
        /// The endpoint.
        endpoint: SerialEndpoint,
        /// The system's words.
        reason: String,
    },
}

impl SerialError {
    /// Whether the user named something that is not there to open (a typo, the wrong path):
    /// bad input, as an unresolvable host name is.
    pub(crate) fn is_bad_input(&self) -> bool {
        matches!(
            self,
            SerialError::NotFound { .. } | SerialError::NotASerialPort { .. }
        )
    }
}

fn ports_hint(ports: &[PortInfo]) -> String {
    if ports.is_empty() {
        return "no serial ports found (`antplan ports` lists them; is the radio plugged in?)"
            .to_string();
    }
    let names: Vec<&str> = ports.iter().map(|p| p.path.as_str()).collect();
    format!(
        "serial ports here: {} (`antplan ports` says more)",
        names.join(", ")
    )
}

/// One serial port of this machine.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PortInfo {
    /// The device path.
    pub path: String,
    /// `usb`, `pci`, `bluetooth` or `other`.
    pub kind: &'static str,
    /// USB vendor and product ids, when it is a USB device.
    pub usb_id: Option<(u16, u16)>,
    /// USB manufacturer string, when known.
    pub manufacturer: Option<String>,
    /// USB product string, when known.
    pub product: Option<String>,
    /// USB serial number, when known.
    pub serial_number: Option<String>,
}

/// Where Linux lists tty devices; the port scan without it would panic inside `serialport`.
#[cfg(target_os = "linux")]
const SYS_CLASS_TTY: &str = "/sys/class/tty";

/// The serial ports of this machine, by path (empty when there are none or they cannot be
/// listed).
pub fn list_ports() -> Vec<PortInfo> {
    #[cfg(target_os = "linux")]
    if !Path::new(SYS_CLASS_TTY).is_dir() {
        return Vec::new();
    }
    let mut ports: Vec<PortInfo> = tokio_serial::available_ports()
        .unwrap_or_default()
        .into_iter()
        .map(|p| {
            let mut info = PortInfo {
                path: p.port_name,
                kind: "other",
                usb_id: None,
                manufacturer: None,
                product: None,
                serial_number: None,
            };
            match p.port_type {
                tokio_serial::SerialPortType::UsbPort(u) => {
                    info.kind = "usb";
                    info.usb_id = Some((u.vid, u.pid));
                    info.manufacturer = u.manufacturer;
                    info.product = u.product;
                    info.serial_number = u.serial_number;
                }
                tokio_serial::SerialPortType::PciPort => info.kind = "pci",
                tokio_serial::SerialPortType::BluetoothPort => info.kind = "bluetooth",
                tokio_serial::SerialPortType::Unknown => {}
            }
            info
        })
        .collect();
    ports.sort_by(|a, b| a.path.cmp(&b.path));
    ports.dedup_by(|a, b| a.path == b.path);
    ports
}

/// What the system said when the port would not open, in [`SerialError`] terms.
fn classify(endpoint: &SerialEndpoint, e: &tokio_serial::Error) -> SerialError {
    use std::io::ErrorKind as Io;
    use tokio_serial::ErrorKind as K;
    let path = endpoint.path.clone();
    let endpoint = endpoint.clone();
    match e.kind {
        K::NoDevice => SerialError::Busy { endpoint, path },
        K::Io(Io::PermissionDenied) => SerialError::PermissionDenied { endpoint, path },
        K::Io(Io::NotFound) => SerialError::NotFound {
            endpoint,
            path,
            ports: list_ports(),
        },
        // TIOCEXCL or tcgetattr on something that is not a terminal (ENOTTY).
        _ if Path::new(&path).exists() && !is_char_device(&path) => SerialError::NotASerialPort {
            endpoint,
            path,
            ports: list_ports(),
        },
        _ => SerialError::Other {
            endpoint,
            reason: e.description.clone(),
        },
    }
}

fn is_char_device(path: &str) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        std::fs::metadata(path).is_ok_and(|m| m.file_type().is_char_device())
    }
    #[cfg(not(unix))]
    {
        let _ = path;
        true
    }
}

/// Opens the port 8N1 with the endpoint's baud and flow control, exclusively (a second opener,
/// us or another program, gets "busy"). Needs a tokio runtime.
fn open_port(endpoint: &SerialEndpoint) -> Result<SerialStream, SerialError> {
    let flow = match endpoint.flow_control {
        FlowControl::None => tokio_serial::FlowControl::None,
        FlowControl::RtsCts => tokio_serial::FlowControl::Hardware,
    };
    let builder = tokio_serial::new(&endpoint.path, endpoint.baud)
        .data_bits(tokio_serial::DataBits::Eight)
        .parity(tokio_serial::Parity::None)
        .stop_bits(tokio_serial::StopBits::One)
        .flow_control(flow);
    SerialStream::open(&builder).map_err(|e| classify(endpoint, &e))
}

/// A MAVLink connection over a serial port: MAVLink 2 out (signed with a key), v1 or v2 in as
/// [`SerialConnection::open`] was told.
pub(crate) struct SerialConnection {
    reader: Mutex<AsyncMavlinkReader<ReadHalf<SerialStream>>>,
    writer: Mutex<WriteHalf<SerialStream>>,
    framer: Framer,
}

impl std::fmt::Debug for SerialConnection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SerialConnection")
            .field("signed", &self.framer.signing().is_some())
            .finish()
    }
}

impl SerialConnection {
    /// Opens the port. With `signing`, everything sent is signed and only validly signed
    /// MAVLink 2 frames are received; without, MAVLink 1 is accepted too.
    pub(crate) fn open(
        endpoint: &SerialEndpoint,
        signing: Option<&SigningKey>,
    ) -> Result<SerialConnection, SerialError> {
        let port = open_port(endpoint)?;
        let (reader, writer) = tokio::io::split(port);
        // A few frames of read-ahead; the reader grows it to one whole frame at least.
        let capacity = (endpoint.baud / 100).clamp(1024, 8192) as usize;
        Ok(SerialConnection {
            reader: Mutex::new(AsyncMavlinkReader::with_capacity(capacity, reader)),
            writer: Mutex::new(writer),
            framer: Framer::new(signing),
        })
    }

    /// The next CRC-valid frame (validly signed, with a key); an I/O error when the port fails
    /// or goes away.
    pub(crate) async fn recv_raw(&self) -> Result<MAVLinkMessageRaw, MessageReadError> {
        let mut reader = self.reader.lock().await;
        match self.framer.signing() {
            Some(signing) => {
                reader
                    .read_raw_message_signed::<MavMessage>(MavlinkVersion::V2, Some(signing))
                    .await
            }
            None => reader.read_any_raw_message::<MavMessage>().await,
        }
    }

    /// Sends one message as MAVLink 2 with the next sequence number.
    pub(crate) async fn send(
        &self,
        header: &MavHeader,
        msg: &MavMessage,
    ) -> Result<usize, MessageWriteError> {
        let mut writer = self.writer.lock().await;
        let bytes = self.framer.encode(header, msg)?;
        writer.write_all(&bytes).await?;
        Ok(bytes.len())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn endpoint(path: &str) -> SerialEndpoint {
        SerialEndpoint {
            path: path.to_string(),
            baud: 57600,
            flow_control: FlowControl::None,
        }
    }

    fn error(kind: tokio_serial::ErrorKind) -> tokio_serial::Error {
        tokio_serial::Error::new(kind, "the system's words")
    }

    #[test]
    fn each_open_failure_says_what_to_do() {
        use std::io::ErrorKind as Io;
        use tokio_serial::ErrorKind as K;
        let e = endpoint("/dev/ttyUSB7");
        let msg = classify(&e, &error(K::Io(Io::PermissionDenied))).to_string();
        assert!(
            msg.starts_with(
                "cannot open serial:/dev/ttyUSB7:57600: permission denied on /dev/ttyUSB7"
            ) && msg.contains("sudo usermod -aG dialout $USER, then log in again"),
            "{msg}"
        );
        let msg = classify(&e, &error(K::NoDevice)).to_string();
        assert!(
            msg.contains("/dev/ttyUSB7 is busy") && msg.contains("ModemManager"),
            "{msg}"
        );
        let not_found = classify(&e, &error(K::Io(Io::NotFound)));
        assert!(not_found.is_bad_input());
        let msg = not_found.to_string();
        assert!(
            msg.contains("/dev/ttyUSB7 does not exist") && msg.contains("antplan ports"),
            "{msg}"
        );
        let msg = classify(&e, &error(K::Unknown)).to_string();
        assert_eq!(
            msg,
            "cannot open serial:/dev/ttyUSB7:57600: the system's words"
        );
        // A regular file is no serial port.
        let file = tempfile::NamedTempFile::new().unwrap();
        let path = file.path().to_str().unwrap();
        let err = classify(&endpoint(path), &error(K::Unknown));
        assert!(err.is_bad_input());
        assert!(
            err.to_string()
                .contains(&format!("{path} is not a serial port")),
            "{err}"
        );
    }

    #[test]
    fn the_hint_lists_the_ports_or_says_there_are_none() {
        assert!(ports_hint(&[]).starts_with("no serial ports found"));
        let port = PortInfo {
            path: "/dev/ttyUSB0".into(),
            kind: "usb",
            usb_id: Some((0x0403, 0x6015)),
            manufacturer: None,
            product: None,
            serial_number: None,
        };
        let two = [
            port.clone(),
            PortInfo {
                path: "/dev/ttyACM0".into(),
                ..port
            },
        ];
        assert_eq!(
            ports_hint(&two),
            "serial ports here: /dev/ttyUSB0, /dev/ttyACM0 (`antplan ports` says more)"
        );
    }
}
