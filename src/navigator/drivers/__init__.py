"""The hardware edge: device drivers that turn sensors into navigator.types values."""
