#!/bin/sh
# SPDX-License-Identifier: MIT
# Runs inside a throwaway Debian 12 root where scripts/install-test has
# installed the rfcam packages: checks that everything landed and works, then
# purges the packages and checks that nothing of them is left.
set -eu
fail=0
ok() { echo "ok   $*"; }
bad() { echo "FAIL $*"; fail=1; }
check() { desc=$1; shift; if "$@" >/tmp/check.out 2>&1; then ok "$desc"; else bad "$desc"; sed 's/^/     /' /tmp/check.out; fi; }

for p in rfcam rfcam-mcu-firmware python3-rfcam; do
  check "package $p installed" sh -c "dpkg-query -W -f='\${Status}' $p | grep -q 'install ok installed'"
done
check "rfcamd and rfcam are on PATH and run" sh -c 'rfcamd --help >/dev/null && rfcam --help >/dev/null'
check "rfcam sim list runs (libraries resolve)" sh -c 'rfcam sim list | grep -q bin'
check "system user rfcamd exists" getent passwd rfcamd
for g in video gpio dialout; do
  check "rfcamd is in group $g" sh -c "id -nG rfcamd | tr ' ' '\n' | grep -qx $g"
done
check "state directory /var/lib/rfcamd belongs to rfcamd" sh -c '[ "$(stat -c %U /var/lib/rfcamd)" = rfcamd ]'
check "unit installed" test -f /lib/systemd/system/rfcamd.service
check "unit enabled at boot" test -L /etc/systemd/system/multi-user.target.wants/rfcamd.service
check "systemd-analyze verify passes on the installed unit" systemd-analyze verify /lib/systemd/system/rfcamd.service
check "udev rule installed" test -f /lib/udev/rules.d/99-rfcamd.rules
check "sysusers and tmpfiles snippets installed" test -f /usr/lib/sysusers.d/rfcamd.conf -a -f /usr/lib/tmpfiles.d/rfcamd.conf
check "default configuration is a conffile" sh -c 'dpkg-query -W -f="\${Conffiles}" rfcam | grep -q /etc/rfcam/rfcamd.toml'
check "rfcamd --check accepts the installed configuration (as rfcamd)" \
  runuser -u rfcamd -- rfcamd --config /etc/rfcam/rfcamd.toml --check
check "rfcamd --check accepts the installed virtual-rig example" \
  rfcamd --config /usr/share/rfcam/examples/sim.toml --check
check "man pages installed" test -f /usr/share/man/man8/rfcamd.8.gz -a -f /usr/share/man/man1/rfcam.1.gz
check "firmware ELF and .bin installed" test -s /usr/lib/rfcam/firmware/rfcam-mcu-stm32f405.elf -a -s /usr/lib/rfcam/firmware/rfcam-mcu-stm32f405.bin
check "firmware flashing notes installed" test -f /usr/share/doc/rfcam-mcu-firmware/README.flashing
check "python3 -c 'import rfcam_client'" python3 -c 'import rfcam_client; assert rfcam_client.MAGIC == 0x31434652'

# The installed daemon on the installed virtual-rig example, on its own ports,
# serving the installed client: a frame over TCP from the installed rfcam.
sed -E 's/^port = ([0-9]+)/port = 2\1/' /usr/share/rfcam/examples/sim.toml >/tmp/sim.toml
sed -i 's|^file = "rig-8.toml".*|file = "/usr/share/rfcam/examples/rig-8.toml"|' /tmp/sim.toml
port=$(sed -n '/^\[server\]/,/^\[/s/^port = \([0-9]*\).*/\1/p' /tmp/sim.toml)
runuser -u rfcamd -- rfcamd --config /tmp/sim.toml >/tmp/rfcamd.log 2>&1 &
pid=$!
check "the installed rfcamd serves a frame to the installed rfcam get (port $port)" \
  rfcam get --port "$port" --timeout 60 --out /tmp/edges.png
check "... and to the installed Python client" python3 -c "
import rfcam_client
c = rfcam_client.Client('127.0.0.1', $port)
f = c.get_frame()
assert f.meta['width'] == 640 and f.meta['height'] == 480, f.meta
"
kill -TERM $pid; wait $pid || true
grep -q . /tmp/rfcamd.log || true

# Something the daemon writes at run time, which purge must remove too.
echo "# written by the console's save" >/etc/rfcam/calibration.toml
check "purge succeeds" apt-get purge -y -qq rfcam rfcam-mcu-firmware python3-rfcam
for f in /usr/bin/rfcamd /usr/bin/rfcam /lib/systemd/system/rfcamd.service \
         /etc/systemd/system/multi-user.target.wants/rfcamd.service /etc/rfcam /var/lib/rfcamd \
         /lib/udev/rules.d/99-rfcamd.rules /usr/lib/sysusers.d/rfcamd.conf /usr/lib/tmpfiles.d/rfcamd.conf \
         /usr/lib/rfcam /usr/share/rfcam /usr/share/doc/rfcam /usr/lib/python3/dist-packages/rfcam_client.py; do
  check "purged: $f is gone" sh -c "! [ -e $f ] && ! [ -L $f ]"
done
check "no rfcam package left in dpkg's database" sh -c '! dpkg -l | grep -E "^.. +(rfcam|python3-rfcam)"'
[ $fail -eq 0 ] && echo "install test: all checks passed"
exit $fail
