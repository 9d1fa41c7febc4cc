# hexrun: build, test and run.  POSIX make friendly.
PYTHON ?= python3
VENV   := .venv
VPY    := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: venv develop test lint run clean

venv: $(STAMP)

# Reinstalls only when requirements.txt changes (torch is big: install once).
$(STAMP): requirements.txt
	test -x $(VPY) || $(PYTHON) -m venv $(VENV)
	$(VPY) -m pip install --disable-pip-version-check -q -r requirements.txt
	touch $(STAMP)

# maturin sets PYO3_BUILD_EXTENSION_MODULE/PYO3_CONFIG_FILE; a separate target
# dir keeps it from invalidating the plain `cargo test` build (and vice versa),
# so a rebuild without Rust changes takes ~3 s.
develop: venv
	VIRTUAL_ENV=$(CURDIR)/$(VENV) PATH=$(CURDIR)/$(VENV)/bin:$$PATH \
		$(VENV)/bin/maturin develop --release --quiet --target-dir target/py

test: develop
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	cargo fmt --all --check
	cargo clippy --workspace --all-targets -- -D warnings
	RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --workspace --quiet
	cargo test --workspace --release
	$(VPY) -m pytest -q tests

# Fixes what ruff can fix and formats the Python code.
lint: venv
	$(VENV)/bin/ruff check --fix .
	$(VENV)/bin/ruff format .

run: develop
	$(VPY) -m training.main

clean:
	rm -rf target $(VENV)
