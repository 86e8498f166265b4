#!/bin/busybox sh
# /init of the busybox initramfs that run-systemd-test.sh boots: loads the block and filesystem
# modules Debian's kernel has as modules (virtio_pci, virtio_blk, ext4 and what kmod says they
# need, listed in /modules.list in load order), mounts the bookworm root from /dev/vda and hands
# over to its /sbin/init, which is systemd: from there on PID 1 is systemd, not this script.
/bin/busybox --install -s /bin
export PATH=/bin:/sbin
mount -t proc proc /proc
mount -t sysfs sysfs /sys
mount -t devtmpfs devtmpfs /dev
exec </dev/console >/dev/console 2>&1
say() { echo "initramfs: $*"; }
halt_now() { say "$*"; sync; poweroff -f; }
while read -r name path; do
  # A module the kernel already has (built in, or loaded as a dependency) says "File exists".
  insmod "$path" 2>/tmp/err || grep -q "File exists" /tmp/err || say "insmod $name: $(cat /tmp/err)"
done </modules.list
# virtio_blk probes asynchronously: wait for the disk node.
i=0
while [ ! -b /dev/vda ] && [ $i -lt 100 ]; do sleep 0.1; i=$((i + 1)); done
[ -b /dev/vda ] || halt_now "no /dev/vda: the root disk did not appear"
mkdir -p /newroot
mount -t ext4 -o rw /dev/vda /newroot || halt_now "cannot mount /dev/vda (ext4)"
# /sbin/init is an absolute link (to /lib/systemd/systemd): resolve it inside the new root.
chroot /newroot /bin/test -x /sbin/init || halt_now "no /sbin/init on the root disk"
say "root mounted, switching to /sbin/init -> $(readlink /newroot/sbin/init)"
umount /proc /sys
mount --move /dev /newroot/dev
exec switch_root /newroot /sbin/init
