"""RS-485 frame protocol, Bi-Phase Mark line code, serial transport, driver, emulator, sniffer.

The driver, arm emulator and sniffer are nodes.
"""
