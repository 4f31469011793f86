#!/usr/bin/env bash
# The results/reduced_budget/ folder name of an env id: LandmarkCapture-2A2L-v0 -> 2a2l, PredatorPrey-SPP-v0 -> spp.
set -euo pipefail
echo "$1" | sed -E 's/^[A-Za-z]+-([A-Za-z0-9]+)-v[0-9]+$/\1/' | tr '[:upper:]' '[:lower:]'
