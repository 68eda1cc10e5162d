"""FlexiForce A201 force sensing resistor: sensor model, calibration, driver node (sim, replay and hardware sources) and calibration tool."""
