name: empty
description: no obstacles
