"""Clients of the Frameless service; protocol.py is the wire format every tool shares."""
