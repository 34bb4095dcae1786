"""Type stubs of the compiled contact kernel ``railcorr._core`` (Rust, PyO3)."""

__version__: str
