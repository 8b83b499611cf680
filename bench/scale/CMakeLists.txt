# Long-drive figures (memory and cost per scan as the drive grows); run by bench/scale/run.sh, not
# by bench/run_all.sh unless FUSEMAP_BENCH_LONG=1.
fusemap_bench(scale_audit SOURCES scale_audit.cpp
  DEPS fusemap::frontend fusemap::io fusemap::sim)
