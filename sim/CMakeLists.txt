# sim/: the host CLI lives in sim/cli.
