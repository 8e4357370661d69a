"""Virtual devices on pseudo-terminals that speak the real wire protocols, so the real
pyserial and the real pymycobot can be driven with no hardware attached."""
