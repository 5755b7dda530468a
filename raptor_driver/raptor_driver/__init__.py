"""RS-485 frame protocol, Bi-Phase Mark line code, serial transport, driver, arm emulator and sniffer nodes."""
