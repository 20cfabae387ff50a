"""The `fxtsmc` subcommands, a module each: `build_parser()` (its own argparse parser, prog
`fxtsmc NAME`) and `main(argv) -> exit code`, thin over the studies, the bring-up and the report."""
