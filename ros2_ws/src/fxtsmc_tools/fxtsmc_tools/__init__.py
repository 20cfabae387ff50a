"""fxtsmc command line: simulate, bring-up, report, benchmarks, and ros2-compatible verbs for wheel-only installs."""
