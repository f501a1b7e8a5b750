"""Benchmarks of the NFTSMC stack: commands that print figures for docs/benchmarks.md and
docs/reliability.md, not tests.  Each module runs with ``bash scripts/bench.sh NAME``:

    sim     simulated seconds per wall second (single, batch, solve_ivp); µs per sample
    record  the recorder's bag writer and the recorder node: messages/s, MB/s
    loop    the loop's timing at 250-1000 Hz against an rclpy ping-pong floor
    soak    a long realtime run: memory and rate drift
    loss    convergence under injected message loss
    alloc   CPU per published message: a new message or one reused
"""
