#!/usr/bin/env bash
# Run the vcan HIL suite (pytest -m vcan tests/hil) where SocketCAN exists.
#
#   tools/vcan_vm.sh [extra pytest args]
#   tools/vcan_vm.sh --run CMD...     run CMD instead (e.g. benchmarks/bench_can.py)
#
# Natively when this kernel can create vcan0..vcan2 (a Linux machine with CAN support);
# otherwise inside a VM: virtme-ng boots Debian's kernel (linux-image-amd64, which has
# vcan as a module) over the live root filesystem with qemu, without KVM (KVM hangs on
# these machines), creates vcan0..vcan2 (the single leg uses vcan0, the tripod all three,
# leg i on vcan<i>) and runs the suite there. The guest's root is a
# throwaway overlay: results go to out/vcan/ (junit.xml, rc), shared read-write.
# Needs root for apt and for vcan; installs what it lacks. Exit status: the suite's.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
repo=$PWD
results=${LRT_VCAN_RESULTS:-$repo/out/vcan}
mkdir -p "$results"
rm -f "$results/junit.xml" "$results/rc" "$results/where"
run_command=0
if [[ "${1:-}" == "--run" ]]; then shift; run_command=1; fi
suite=(.venv/bin/pytest -p no:cacheprovider -m vcan tests/hil --junitxml "$results/junit.xml" "$@")
(( run_command )) && suite=("$@")

# vcan0 for the single leg; vcan0..vcan2 for the tripod (leg i on bus i).
VCANS=(vcan0 vcan1 vcan2)
make_vcans='for dev in vcan0 vcan1 vcan2; do ip link show $dev >/dev/null 2>&1 || { ip link add dev $dev type vcan && ip link set up $dev; } || exit 1; done'

native_vcan() {
  python3 -c 'import socket; socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)' 2>/dev/null || return 1
  local dev made=0
  for dev in "${VCANS[@]}"; do
    ip link show "$dev" >/dev/null 2>&1 && { made=1; continue; }
    if ! { { modprobe vcan 2>/dev/null || true; } && ip link add dev "$dev" type vcan 2>/dev/null && ip link set up "$dev"; }; then
      (( made )) || return 1  # no vcan at all here: the VM
      echo "vcan: this kernel has SocketCAN and some of ${VCANS[*]}, but $dev cannot be created (root?): create it" \
           "(docs/can.md, Bringing up a bus) and run again" >&2
      exit 1
    fi
    made=1
  done
}

if native_vcan; then
  echo "vcan: this kernel has SocketCAN: running the suite natively on ${VCANS[*]}"
  echo native > "$results/where"
  set +e
  PATH="$repo/.venv/bin:$PATH" "${suite[@]}"
  echo $? > "$results/rc"
  set -e
else
  echo "vcan: this kernel has no SocketCAN: running the suite in a VM (virtme-ng, qemu without KVM)"
  # Real time at 1 kHz needs native vcan: the emulated VM is many times slower.
  (( run_command )) || suite=(.venv/bin/pytest -p no:cacheprovider -m "vcan and not native_realtime" tests/hil
                              --junitxml "$results/junit.xml" "$@")
  missing=()
  for pkg in linux-image-amd64 qemu-system-x86 busybox-static; do
    dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
  done
  if (( ${#missing[@]} )); then
    [[ $(id -u) -eq 0 ]] || { echo "vcan: need root to apt-get install ${missing[*]}" >&2; exit 1; }
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}"
  fi
  [[ -x .venv/bin/vng ]] || .venv/bin/python -m pip install -q "virtme-ng>=1.42"
  kernel=$(ls -1 /boot/vmlinuz-* | sort -V | tail -n 1)
  echo vm > "$results/where"
  printf -v suite_cmd '%q ' "${suite[@]}"
  guest="modprobe vcan && { $make_vcans; } && cd '$repo' && \
    LRT_IN_VM=1 PATH='$repo/.venv/bin':\$PATH $suite_cmd; echo \$? > '$results/rc'"
  set +e
  PATH="$repo/.venv/bin:$PATH" timeout 3000 vng --run "$kernel" --disable-kvm --force-9p --user root \
    --memory 2G --cpus 2 --rwdir "$repo" --rwdir "$results" --exec "$guest" 2>&1 | cat
  # (through a pipe: vng reopens its output, which would overwrite a log file from its start)
  echo "vcan: the VM exited with ${PIPESTATUS[0]}"
  set -e
fi
[[ -f "$results/rc" ]] || { echo "vcan: the suite did not run (no $results/rc)" >&2; exit 1; }
exit "$(cat "$results/rc")"
