#!/usr/bin/env bash
# Installs the Debian packages the Python stack needs, once: open3d's wheel links
# libusb; its offscreen renderer needs Vulkan; ENHSP (up-enhsp) runs on a Java 17 JRE.
# Packages already present are not touched, so a second run does nothing.
set -euo pipefail
# chromium: the report test loads the HTML report in a real headless browser.
debs=(libusb-1.0-0 libvulkan1 mesa-vulkan-drivers libgl1 libgomp1 chromium)
missing=()
for d in "${debs[@]}"; do
  dpkg-query -W -f='${Status}' "$d" 2>/dev/null | grep -q "install ok installed" || missing+=("$d")
done
# ENHSP needs Java 17 or newer.
java_major=$(java -version 2>&1 | sed -n 's/.*version "\([0-9]*\).*/\1/p' | head -n 1)
if [ -z "$java_major" ] || [ "$java_major" -lt 17 ]; then missing+=(openjdk-17-jre-headless); fi
if [ ${#missing[@]} -eq 0 ]; then exit 0; fi
echo "setup: installing Debian packages: ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null 2>&1 || { echo "setup: need root or sudo to install ${missing[*]}" >&2; exit 1; }
  SUDO=sudo
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
