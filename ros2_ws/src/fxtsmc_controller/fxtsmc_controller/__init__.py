"""The nonsingular fixed-time sliding-mode law (Arteaga, Moulay, Defoort 2024) as a pure numpy core, and its controller node."""
