<mujoco model="frames">
    <compiler angle="radian"/>
    <default><default class="up"><site pos="0 0 0.5"/></default></default>
    <worldbody>
      <frame pos="0 0 1" euler="0 0 1.5707963267948966">
        <body name="arm">
          <joint name="j" axis="0 0 1"/>
          <frame pos="1 0 0" childclass="up">
            <site name="tip"/>
            <frame quat="0 1 0 0"><site name="under" pos="0 1 0"/></frame>
          </frame>
        </body>
      </frame>
    </worldbody>
  </mujoco>
