"""Datasheet constants shared by the regulator driver (``regulators``) and the devices it is tested
against (``fake_devices``), so that neither imports the other for them.

- MCP4728 (quad 12-bit DAC): internal reference 2.048 V (datasheet DS22187E, section 4.2).
- ADS1115 (16-bit ADC): programmable-gain full-scale ranges [V] and data rates [samples/s], each
  mapped to its config-register code (datasheet SBAS444, tables 8.3 and 8.4).
"""

from __future__ import annotations

MCP4728_INTERNAL_VREF_V = 2.048
ADS1115_PGA_FSR_V = {6.144: 0, 4.096: 1, 2.048: 2, 1.024: 3, 0.512: 4, 0.256: 5}
ADS1115_DATA_RATES = {8: 0, 16: 1, 32: 2, 64: 3, 128: 4, 250: 5, 475: 6, 860: 7}
