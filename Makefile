# The README's commands. Each sets up the environment on first use (env/bootstrap: a cached Debian 13 root
# where dolfinx >= 0.9 is not installed natively).
.PHONY: demo test test-all lint docs benchmark
RUN := env/run
PYTEST := $(RUN) python3 -m pytest -q -n 2 --dist loadgroup --durations=8

# a blade punctures the paper's skin: force drop, crack, events, summary, pictures (about 40 s after set-up)
demo:
	$(RUN) python3 demos/puncture.py

# lint first (seconds), then the suite (what CI runs); test-all adds the heavy tier: second routes to results the
# suite already checks (tests marked heavy)
test: lint
	$(PYTEST) -m "not heavy" tests

test-all: lint
	$(PYTEST) tests

lint:
	$(RUN) python3 -m flake8 skinfem tests benchmarks demos meshes docs
	$(RUN) python3 -m mypy

# the documentation, warnings are errors
docs:
	$(RUN) python3 -m sphinx -W --keep-going -q -b html docs docs/_build/html

benchmark:
	$(RUN) python3 benchmarks/indentation.py
