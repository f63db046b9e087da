#!/bin/bash
# The timed Target policy, whose critic the page plots over distance × time left (paper Figure 6): paper settings,
# a third of the budget (6 M frames), as it feeds a plot only.
FRAMES=${FRAMES:-6000000} exec bash "$(dirname "$0")/policy.sh" timed-target timed-target --seed 16
