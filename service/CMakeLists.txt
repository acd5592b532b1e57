# service (stevedored core)
