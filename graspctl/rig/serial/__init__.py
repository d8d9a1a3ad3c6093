"""Serial backends: the Arduino Nano FSR + HX711 rig (fsr_stream firmware) and a force gauge.

- :mod:`.protocol`: the fsr_stream frame (COBS + CRC-8 + sequence number) and its parser;
  firmware/fsr_stream/PROTOCOL.md is the byte-level description.
- :class:`ArduinoFsrRig`: FsrPads + ReferenceForce over any pyserial URL.
- :class:`SerialForceGauge`: ReferenceForce from a Mark-10 style gauge (``?`` -> ``4.285 N``).
- :mod:`.emulator`: the same devices in a thread behind a pty, for tests without hardware.

Every pyserial error becomes a :class:`~graspctl.errors.RigError` (a port path that does not
exist: :class:`~graspctl.errors.SensorAbsentError`).
"""

from graspctl.rig.serial._port import HostClock
from graspctl.rig.serial.arduino import DEFAULT_BAUD, ArduinoFsrRig
from graspctl.rig.serial.gauge import SerialForceGauge, parse_reading
from graspctl.rig.serial.protocol import FrameParser, ParserStats, Sample, encode_frame

__all__ = [
    "DEFAULT_BAUD",
    "ArduinoFsrRig",
    "FrameParser",
    "HostClock",
    "ParserStats",
    "Sample",
    "SerialForceGauge",
    "encode_frame",
    "parse_reading",
]
