//! `antplan ports`: the serial ports of this machine (path, kind, USB ids, maker and product
//! where known), to find the telemetry radio's path for `--to serial:PATH:BAUD`.

use std::io::Write;
use std::process::ExitCode;

use antplan::link::serial::{list_ports, PortInfo};

/// List the serial ports (telemetry radios, flight controllers on USB).
#[derive(Debug, clap::Args)]
#[command(after_help = "\
One line per port: its path, its kind (usb, pci, bluetooth, other) and, for USB, VID:PID, maker \
and product. A SiK radio on an FTDI adapter shows as 0403:6015 or 0403:6001, a flight controller's \
own USB port as /dev/ttyACM0. Use the path as --to serial:PATH:57600.

Exit status: 0 (also when there are no ports).")]
pub struct PortsArgs {}

/// One port as a line: `PATH  KIND[  VID:PID  MAKER PRODUCT (serial N)]`.
fn line(p: &PortInfo) -> String {
    let mut s = format!("{}  {}", p.path, p.kind);
    if let Some((vid, pid)) = p.usb_id {
        s.push_str(&format!("  {vid:04x}:{pid:04x}"));
    }
    let names: Vec<&str> = [&p.manufacturer, &p.product]
        .into_iter()
        .flatten()
        .map(String::as_str)
        .collect();
    if !names.is_empty() {
        s.push_str("  ");
        s.push_str(&names.join(" "));
    }
    if let Some(n) = &p.serial_number {
        s.push_str(&format!(" (serial {n})"));
    }
    antplan::escape::escape_control(&s)
}

/// Prints the ports, or says there are none.
pub fn run(_args: PortsArgs) -> anyhow::Result<ExitCode> {
    let ports = list_ports();
    let mut out = std::io::stdout().lock();
    if ports.is_empty() {
        writeln!(
            out,
            "no serial ports found (is the radio plugged in? USB radios appear as /dev/ttyUSB* or \
             /dev/ttyACM*)"
        )?;
    }
    for p in &ports {
        writeln!(out, "{}", line(p))?;
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_usb_port_shows_its_ids_and_names() {
        let p = PortInfo {
            path: "/dev/ttyUSB0".into(),
            kind: "usb",
            usb_id: Some((0x0403, 0x6015)),
            manufacturer: Some("FTDI".into()),
            product: Some("FT231X USB UART\u{1b}[2J".into()),
            serial_number: Some("D30A1234".into()),
        };
        assert_eq!(
            line(&p),
            "/dev/ttyUSB0  usb  0403:6015  FTDI FT231X USB UART\\u{1b}[2J (serial D30A1234)"
        );
        let bare = PortInfo {
            path: "/dev/ttyS0".into(),
            kind: "other",
            usb_id: None,
            manufacturer: None,
            product: None,
            serial_number: None,
        };
        assert_eq!(line(&bare), "/dev/ttyS0  other");
    }
}
