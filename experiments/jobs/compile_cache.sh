# Sourced by the device jobs (sweep.sh, gpu_queue.sh): a fresh machine compiles the training program
# again, about a minute of a call; the compile cache a call brought back (OUT/jax_cache.tgz) spares that
# where the program is the same (same code, JAX and GPU). JAX_COMPILATION_CACHE_DIR must be set.
#
#   restore_compile_cache STATE_DIR   unpack STATE_DIR/jax_cache.tgz, if there, into the cache
#   pack_compile_cache OUT            the cache as OUT/jax_cache.tgz when it fits one returned file (15 MiB)
#                                     and OUT holds fewer than 7 others (a call brings back 8 files)
restore_compile_cache() {
  [ -f "$1/jax_cache.tgz" ] || return 0
  mkdir -p "$JAX_COMPILATION_CACHE_DIR" && tar xzf "$1/jax_cache.tgz" -C "$JAX_COMPILATION_CACHE_DIR" &&
    echo "restored the compile cache ($(ls "$JAX_COMPILATION_CACHE_DIR" | wc -l) entries)"
}
pack_compile_cache() {
  rm -f "$1/jax_cache.tgz"
  [ -d "$JAX_COMPILATION_CACHE_DIR" ] || return 0
  if [ "$(find "$1" -maxdepth 1 -type f | wc -l)" -ge 7 ]; then
    echo "no room for the compile cache among the files a call brings back"
    return 0
  fi
  tar czf "$1/jax_cache.tgz" -C "$JAX_COMPILATION_CACHE_DIR" .
  if [ "$(stat -c %s "$1/jax_cache.tgz")" -gt $((15 * 1048576)) ]; then
    echo "the compile cache is over 15 MiB ($(du -h "$1/jax_cache.tgz" | cut -f1)); not brought back"
    rm -f "$1/jax_cache.tgz"
  fi
}
