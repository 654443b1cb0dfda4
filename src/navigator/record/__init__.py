"""Recording and replay: scan files (JSON, CARMEN logs) into :class:`~navigator.types.LaserScan`."""

from navigator.record.scan_files import (
    FLASER_DEFAULT_RANGE_MAX,
    FRONT_LASER_MAX_PARAMS,
    ScanFileError,
    iter_carmen_scans,
    load_carmen_scan,
    load_scan,
    load_scan_json,
    scan_from_json_dict,
    scan_to_json_dict,
    write_scan_json,
)

__all__ = [
    "FLASER_DEFAULT_RANGE_MAX",
    "FRONT_LASER_MAX_PARAMS",
    "ScanFileError",
    "iter_carmen_scans",
    "load_carmen_scan",
    "load_scan",
    "load_scan_json",
    "scan_from_json_dict",
    "scan_to_json_dict",
    "write_scan_json",
]
