module lower_case
  const jointtarget jhome := [[0,0,0,0,30,0],[9e9,9e9,9e9,9e9,9e9,9e9]];
  Local Const JointTarget jPick:=[[12.5,-20.25,35,0.5,44.75,-90],[9e9,9e9,9e9,9e9,9e9,9e9]];

  proc main()
    moveabsj jhome, v200, fine, tool0;
    MoveAbsj [[-35.125,10,20,-5,60,15.5],[9e9,9e9,9e9,9e9,9e9,9e9]], v500, z10, tool0;
    MOVEABSJ jPick,v100,fine,tool0;
    moveABSj [[40,15.75,-10.5,25,-30,180],[9e9,9e9,9e9,9e9,9e9,9e9]],v100,fine,tool0\wobj:=wobj0;
  endproc
endmodule
