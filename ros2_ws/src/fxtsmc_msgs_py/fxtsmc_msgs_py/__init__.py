"""fxtsmc interface: topic names, QoS profiles, message/numpy conversion, diagnostic layouts."""
