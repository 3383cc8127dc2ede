#!/usr/bin/env bash
# Creates a keystore with every identity `qcar run --secure DIR` needs:
# road, plant, controller-1..N (N = the scenario's controllers, default 2),
# recorder (for [record] / --record). Run it on the rig owner's computer (it
# holds the CA keys); see docs/security.md for copying identities to other
# computers.
#   security/keys-for-run.sh DIR [N_CONTROLLERS] [QCAR]
set -euo pipefail
dir=${1:?usage: keys-for-run.sh DIR [N_CONTROLLERS] [path/to/qcar]}
n=${2:-2}
qcar=${3:-qcar}
[ -e "$dir/ca/identity_ca.pem" ] || "$qcar" keys init "$dir"
add() { [ -d "$dir/identities/$1" ] || "$qcar" keys add "$dir" "$1" --role "$2"; }
add road road
add plant plant
add recorder recorder
for ((i = 1; i <= n; i++)); do add "controller-$i" controller; done
"$qcar" keys info "$dir"
