"""Talking to machines over serial ports: servo controllers (Pololu Maestro, Lynxmotion
SSC-32), GRBL wire benders and the original DIWire. Byte encodings are pure functions; the
links take an open ``serial.Serial`` so tests can hand them a pseudo-terminal."""
