name: jitter
