# Sourced by the scripts that run many independent programs (scripts/memcheck, scripts/fuzz).
#   each_in_parallel FUNCTION ARG...
# Calls FUNCTION once per ARG, as many at a time as the machine has cores, in the order given (put the longest
# first). Each call's output is printed whole when it ends. Fails if any call failed.
each_in_parallel() {
  local fn="$1"
  shift
  local dir
  dir="$(mktemp -d)"
  local i=0 arg
  for arg in "$@"; do
    while [ "$(jobs -rp | wc -l)" -ge "$(nproc)" ]; do wait -n || true; done
    (
      rc=0
      "$fn" "$arg" >"$dir/$i.out" 2>&1 || rc=$?
      cat "$dir/$i.out"
      echo "$rc" >"$dir/$i.rc"
    ) &
    i=$((i + 1))
  done
  wait
  local status=0 n
  for ((n = 0; n < i; n++)); do
    if [ "$(cat "$dir/$n.rc" 2>/dev/null || echo missing)" != 0 ]; then status=1; fi
  done
  rm -rf "$dir"
  return $status
}
