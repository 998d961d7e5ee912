module lower_case
  const jointtarget jhome := [[-0.0178,-0.0518,0.0466,-0.1916,29.9364,0.1074],[9e9,9e9,9e9,9e9,9e9,9e9]];
  Local Const JointTarget jPick:=[[12.4640,-20.2942,35.0208,0.3750,44.7071,-89.9526],[9e9,9e9,9e9,9e9,9e9,9e9]];

  proc main()
    moveabsj jhome, v200, fine, tool0;
    MoveAbsj [[-35.1594,9.9417,20.0329,-5.1129,59.9518,15.5356],[9e9,9e9,9e9,9e9,9e9,9e9]], v500, z10, tool0;
    MOVEABSJ jPick,v100,fine,tool0;
    moveABSj [[39.9897,15.7200,-10.4551,25.0524,-30.0845,179.8520],[9e9,9e9,9e9,9e9,9e9,9e9]],v100,fine,tool0\wobj:=wobj0;
  endproc
endmodule
