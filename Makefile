# The README's two commands. Both set up the environment on first use (env/bootstrap: a cached Debian 13 root
# where dolfinx >= 0.9 is not installed natively).
.PHONY: demo test test-fast benchmark
RUN := env/run

demo:
	$(RUN) python3 demos/indentation.py

test:
	$(RUN) python3 -m pytest -q -n 2 --dist loadfile --durations=8 tests

benchmark:
	$(RUN) python3 benchmarks/indentation.py
