"""Writers of figures, tables and output directories: re-exported from :mod:`uavisac.io`,
where they live at the bottom of the stack (the engine, the simulator and the stores use them
without importing the experiments package)."""

from uavisac.io import (  # noqa: F401 (re-exported)
    atomic_write_bytes,
    atomic_write_netcdf,
    check_out_dir,
    claim_out_dir,
    file_mode,
    finish_out_dir,
    new_figure,
    read_manifest,
    run_identity,
    save_figure,
    update_json,
    write_csv,
)
