# Helpers of the HIL harness: a minimal Linux VM with vcan, for hosts whose kernel has no CAN.
#
# The VM is a Debian kernel booted under qemu's software emulation with a busybox initramfs
# that holds can-utils and the kernel modules for CAN, vcan and a 9p share. The host directory
# given to hil_vm_run appears in the guest at /hil; the guest runs /hil/guest.sh with vcan0 up
# and writes its exit code to /hil/exit-code. Sourced by run.sh.

HIL_KERNEL_VERSION="${HIL_KERNEL_VERSION:-}"

hil_kernel_version() {
    if [ -n "$HIL_KERNEL_VERSION" ]; then echo "$HIL_KERNEL_VERSION"; return; fi
    # The newest Debian kernel image installed (linux-image-amd64).
    ls /boot/vmlinuz-* 2>/dev/null | sed 's|/boot/vmlinuz-||' | sort -V | tail -1
}

# Prints the module and its dependencies, dependencies first, one path per line.
hil_module_closure() {
    local kver="$1" name="$2" dep
    for dep in $(modinfo -k "$kver" -F depends "$name" | tr ',' ' '); do
        hil_module_closure "$kver" "$dep"
    done
    modinfo -k "$kver" -F filename "$name"
}

# Copies a binary and the shared libraries it needs into the root file system.
hil_copy_with_libs() {
    local root="$1" bin="$2" lib
    install -D -m 0755 "$bin" "$root$bin"
    for lib in $(ldd "$bin" 2>/dev/null | grep -o '/[^ ]*'); do
        # 0755: the dynamic loader among them must be executable.
        [ -e "$root$lib" ] || install -D -m 0755 "$lib" "$root$lib"
    done
}

# Copies only the shared libraries a binary needs (the binary itself reaches the guest by 9p).
hil_copy_libs() {
    local root="$1" bin="$2" lib
    for lib in $(ldd "$bin" 2>/dev/null | grep -o '/[^ ]*'); do
        [ -e "$root$lib" ] || install -D -m 0755 "$lib" "$root$lib"
    done
}

# Builds WORKDIR/initrd.gz; binaries whose libraries the guest needs may follow.
hil_build_initramfs() {
    local work="$1"; shift
    local kver root mod
    kver="$(hil_kernel_version)"
    [ -n "$kver" ] || { echo "hil: no kernel in /boot (install linux-image-amd64)" >&2; return 1; }
    root="$work/root"
    rm -rf "$root"
    mkdir -p "$root"/{bin,sbin,proc,sys,dev,tmp,hil,modules,etc,usr/bin}
    install -m 0755 /bin/busybox "$root/bin/busybox"
    for applet in $(/bin/busybox --list); do
        [ "$applet" = busybox ] || ln -sf busybox "$root/bin/$applet"
    done
    for tool in candump cansend canplayer cangen cansequence; do
        command -v "$tool" >/dev/null && hil_copy_with_libs "$root" "$(command -v "$tool")"
    done
    for bin in "$@"; do
        hil_copy_libs "$root" "$bin"
    done
    : > "$root/modules/order"
    for mod in can_raw vcan 9p 9pnet_virtio virtio_pci; do
        hil_module_closure "$kver" "$mod"
    done | awk '!seen[$0]++' | while read -r mod; do
        cp "$mod" "$root/modules/"
        basename "$mod" >> "$root/modules/order"
    done
    cat > "$root/init" <<'INIT'
#!/bin/sh
mount -t proc proc /proc
mount -t sysfs sys /sys
mount -t devtmpfs dev /dev
mkdir -p /dev/shm
mount -t tmpfs tmpfs /dev/shm
mount -t tmpfs tmpfs /tmp
for m in $(cat /modules/order); do insmod "/modules/$m" 2>/dev/null; done
mount -t 9p -o trans=virtio,version=9p2000.L,msize=262144 hil /hil
ip link set lo up
ip link add dev vcan0 type vcan && ip link set vcan0 up
echo "hil-guest: vcan0 up, running /hil/guest.sh"
cd /hil
sh /hil/guest.sh > /hil/guest.log 2>&1
echo $? > /hil/exit-code
sync
poweroff -f
INIT
    chmod 0755 "$root/init"
    (cd "$root" && find . | cpio -o -H newc --quiet | gzip -1) > "$work/initrd.gz"
    echo "/boot/vmlinuz-$kver" > "$work/kernel"
}

# Boots the VM with SHARE mounted at /hil; returns the guest script's exit code.
hil_vm_run() {
    local work="$1" share="$2" timeout_s="${3:-600}"
    rm -f "$share/exit-code"
    timeout "$timeout_s" qemu-system-x86_64 -accel tcg -m 768 -smp 1 -nographic -no-reboot \
        -kernel "$(cat "$work/kernel")" -initrd "$work/initrd.gz" \
        -append "console=ttyS0 quiet panic=-1" \
        -virtfs "local,path=$share,mount_tag=hil,security_model=none,id=hil" \
        > "$work/console.log" 2>&1 || true
    if [ ! -f "$share/exit-code" ]; then
        echo "hil: the VM did not finish its script (console log follows)" >&2
        tail -40 "$work/console.log" >&2
        return 125
    fi
    return "$(cat "$share/exit-code")"
}

# Whether this host can create vcan interfaces itself.
hil_native_vcan() {
    [ "$(id -u)" = 0 ] || return 1
    modprobe vcan 2>/dev/null || true
    ip link add dev hilprobe0 type vcan 2>/dev/null || return 1
    ip link del dev hilprobe0
}
