# The C compiler command that CasADi's jit runs for sstopt.solvers.kernels: a disk cache.
#
#   sh kernel_cc.sh CACHE_DIR STAMP CC ARGS...
#
# run by the shell that CasADi's "shell" importer starts (a POSIX shell script, so that a
# cached kernel costs no interpreter start).  ARGS hold one C source (*.c) and the shared
# object after -o.  The object's key is the SHA-256 of STAMP (the compiler's identity),
# CC, the arguments other than those two paths, and the source's bytes; CasADi's generated
# source is a deterministic function of the kernel (no file names in it), so the key names
# exactly this compilation.  A hit copies the cached object; a miss compiles, then copies
# the object into a temporary file of the cache and renames it there (a half-written
# object is never found).  Without sha256sum (or shasum) it compiles every time.
#
# One process compiles a given object at a time (the directory KEY.lock, taken by mkdir;
# one older than LOCK_STALE_MIN minutes is left over from a process that was killed, and
# taken over): another that needs it meanwhile does not wait, it fails at once and leaves
# the file "busy" beside its object, so that the caller goes on with the symbolic function
# and asks again later (sstopt.solvers.kernels.failed).
#
# When the compiler is stopped by a signal (the user's Ctrl-C reaches the whole foreground
# process group, while system(3) makes the calling process ignore it), the file
# "interrupted" is written beside the object, so that the caller raises the interrupt it
# did not receive.
LOCK_STALE_MIN=2
cache=$1
stamp=$2
shift 2
src=
obj=
prev=
for a in "$@"; do
    [ "$prev" = "-o" ] && obj=$a
    case $a in *.c) src=$a ;; esac
    prev=$a
done
here=$(dirname "$obj")
trap 'touch "$here/interrupted"; exit 130' INT TERM
if command -v sha256sum >/dev/null 2>&1; then
    hash_cmd=sha256sum
elif command -v shasum >/dev/null 2>&1; then
    hash_cmd="shasum -a 256"
else
    exec "$@"
fi
if [ -z "$src" ] || [ -z "$obj" ]; then
    exec "$@"
fi
key=$(
    {
        printf '%s\n' "$stamp"
        for a in "$@"; do
            [ "$a" = "$src" ] || [ "$a" = "$obj" ] || printf '%s\n' "$a"
        done
        cat "$src"
    } | $hash_cmd | cut -c1-64
)
cached="$cache/$key.so"
if [ -f "$cached" ]; then
    exec cp "$cached" "$obj"
fi
mkdir -p "$cache" || exit 1
lock="$cache/$key.lock"
if ! mkdir "$lock" 2>/dev/null; then
    if [ -n "$(find "$lock" -maxdepth 0 -mmin +$LOCK_STALE_MIN 2>/dev/null)" ]; then
        rmdir "$lock" 2>/dev/null
        mkdir "$lock" 2>/dev/null || { touch "$here/busy"; exit 1; }
    else
        touch "$here/busy"
        exit 1
    fi
fi
trap 'rmdir "$lock" 2>/dev/null; touch "$here/interrupted"; exit 130' INT TERM
"$@"
rc=$?
if [ $rc -ne 0 ]; then
    rmdir "$lock" 2>/dev/null
    [ $rc -gt 128 ] && touch "$here/interrupted"
    exit 1
fi
# publish a copy: written beside the cache's objects, then renamed into place
tmp="$cache/.build-$$-$key.so"
cp "$obj" "$tmp" && mv -f "$tmp" "$cached"
rm -f "$tmp"
rmdir "$lock" 2>/dev/null
exit 0
