"""Physical constants and sensor figures shared by every package (no ROS, no NumPy).

One definition each: the nodes, the simulator, the sensor models, the control laws and
the evaluation harness import them from here.
"""

G = 9.80665
"""Standard gravity, m/s^2."""

FSR_FULL_SCALE_N = 111.0
"""FlexiForce A201 rated range, N (the 0-111 N version the thesis uses); every force
parameter of the graph is bounded by it."""

FSR_RATE_HZ = 62.5
"""Sampling rate of the FSR, Hz (thesis section 3.3: one sample every 16 ms)."""

MOUSE_RATE_HZ = 1000.0
"""Report rate of each laser mouse, Hz."""

SENSOR_SEPARATION_M = 0.035
"""Distance d between the two mice on the finger, m ((3.29))."""
