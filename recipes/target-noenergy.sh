#!/bin/bash
# The Target policy without the energy penalty (paper Figure 7): recipes/target.sh with --energy-weight 0.
exec bash "$(dirname "$0")/policy.sh" target-noenergy target --energy-weight 0 --seed 16
