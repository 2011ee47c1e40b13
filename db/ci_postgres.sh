#!/usr/bin/env bash
# Source from .ci/run (as root) to test storage against a real PostgreSQL:
#   source db/ci_postgres.sh
# Installs Debian's postgresql if missing, starts a throwaway cluster on
# 127.0.0.1:55432 (trust auth, loopback only), creates dressing_test, exports
# DRESSING_TEST_POSTGRES_URL for tests/test_storage_postgres.py and stops the
# cluster when the calling shell exits. Any failure only warns: those tests
# then skip.
_dressing_pg() {
  local port=55432 bin dir
  if ! ls -d /usr/lib/postgresql/*/bin >/dev/null 2>&1 && command -v apt-get >/dev/null 2>&1; then
    apt-get install -y -qq --no-install-recommends postgresql >/dev/null || return 1
  fi
  bin=$(ls -d /usr/lib/postgresql/*/bin 2>/dev/null | sort -V | tail -1)
  [ -n "$bin" ] && id postgres >/dev/null 2>&1 || return 1
  dir=$(mktemp -d /tmp/dressing-pg.XXXXXX) && chown postgres "$dir" || return 1
  su postgres -c "$bin/initdb -D $dir/data -U postgres --auth=trust" >/dev/null || return 1
  su postgres -c "$bin/pg_ctl -D $dir/data -o '-c listen_addresses=127.0.0.1 -p $port -k $dir' -l $dir/log -w start" \
    >/dev/null || return 1
  su postgres -c "$bin/psql -h 127.0.0.1 -p $port -U postgres -qc 'CREATE DATABASE dressing_test'" >/dev/null || return 1
  export DRESSING_TEST_POSTGRES_URL="postgresql+psycopg2://postgres@127.0.0.1:$port/dressing_test"
  trap "su postgres -c '$bin/pg_ctl -D $dir/data -m fast stop' >/dev/null 2>&1; rm -rf '$dir'" EXIT
}
_dressing_pg || echo "warning: no PostgreSQL for the storage tests (they will skip)"
