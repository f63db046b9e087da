#!/bin/bash
# The timed Target policy, whose critic the page plots over distance × time left (paper Figure 6): paper settings,
# 60 minutes like the others (at 6 M frames it diverged in 12 of 100 evaluation episodes; docs/policies.md).
exec bash "$(dirname "$0")/policy.sh" timed-target timed-target --seed 16
