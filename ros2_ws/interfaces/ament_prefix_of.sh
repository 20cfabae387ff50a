# Usage: sh ament_prefix_of.sh PACKAGE
# Prints the first prefix on AMENT_PREFIX_PATH whose ament index lists PACKAGE
# (<prefix>/share/ament_index/resource_index/packages/PACKAGE), leaving out the fallback folder
# that `make build` fills from ros2_ws/interfaces (that of this checkout, or of any other fxtsmc
# checkout whose env.sh was sourced); exits 1 when there is none. The Makefile and env.sh ask
# it whether a ROS install (or a wheel) already provides an interface package that
# ros2_ws/interfaces would otherwise build.
package="$1"
old_ifs="$IFS"
IFS=:
for prefix in ${AMENT_PREFIX_PATH:-}; do
    case "$prefix" in "" | */ros2_ws/install/fallback/*) continue ;; esac
    if [ -e "$prefix/share/ament_index/resource_index/packages/$package" ]; then
        IFS="$old_ifs"
        echo "$prefix"
        exit 0
    fi
done
IFS="$old_ifs"
exit 1
