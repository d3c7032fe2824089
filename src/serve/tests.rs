//! Tests of the real server on loopback, driven by a russh client.
