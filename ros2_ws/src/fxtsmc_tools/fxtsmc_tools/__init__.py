"""fxtsmc command line: simulate, bring-up, report, and ros2-compatible verbs for wheel-only installs."""
