"""Two darkfield laser-mouse slip sensors: sensor model, driver node (sim, replay and evdev sources) and the streaming slip filter node (3.28), (3.29)."""
